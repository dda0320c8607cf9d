#include "train/trainer.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>

#include <nlohmann/json.hpp>

#include "generator/random.hpp"
#include "train/batches.hpp"
#include "train/checkpoint.hpp"
#include "train/model_state.hpp"
#include "train/nn/gemm.hpp"
#include "train/nn/threads.hpp"
#include "train/relabel.hpp"
#include "train/repeats.hpp"

namespace raygate::train {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

// JSON has no NaN: store null, read it back as NaN.
json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double number(const json& j) { return j.is_number() ? j.get<double>() : kNaN; }

json to_json(const EpochReport& e) {
  return {{"epoch", e.epoch},           {"train_loss", number(e.train_loss)},
          {"val_loss", number(e.val_loss)}, {"val_accuracy", number(e.val_accuracy)},
          {"seconds", e.seconds},       {"samples_per_second", e.samples_per_second}};
}

EpochReport epoch_from_json(const json& j) {
  EpochReport e;
  e.epoch = j.at("epoch").get<int>();
  e.train_loss = number(j.at("train_loss"));
  e.val_loss = number(j.at("val_loss"));
  e.val_accuracy = number(j.at("val_accuracy"));
  e.seconds = number(j.at("seconds"));
  e.samples_per_second = number(j.at("samples_per_second"));
  return e;
}

// The data a run saw, to refuse resuming on other data: each shard's name and step count.
json data_signature(const TrainingData& data) {
  json shards = json::array();
  for (const auto& s : data.shards())
    shards.push_back({{"name", std::filesystem::path(s.path()).filename().string()}, {"states", s.num_steps()}});
  return shards;
}

std::string duration_text(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long s = std::lround(seconds);
  char buf[32];
  if (s >= 3600) std::snprintf(buf, sizeof buf, "%ldh%02ldm", s / 3600, (s / 60) % 60);
  else if (s >= 60) std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
  else std::snprintf(buf, sizeof buf, "%lds", s);
  return buf;
}

// Progress lines on stderr: rewritten in place on a terminal, at most one every few
// seconds otherwise (logs stay short).
class Progress {
 public:
  explicit Progress(bool enabled) : enabled_(enabled), tty_(enabled && isatty(2)) {}
  void batch(int epoch, int epochs, size_t b, size_t batches, double loss, double samples_per_s, double eta_s) {
    if (!enabled_) return;
    const auto now = Clock::now();
    const double since = std::chrono::duration<double>(now - last_).count();
    if (b + 1 < batches && since < (tty_ ? 0.25 : 5.0)) return;
    last_ = now;
    std::fprintf(stderr, "%sepoch %d/%d  batch %zu/%zu  loss %.5f  %.1f samples/s  ETA %s%s", tty_ ? "\r\033[K" : "",
                 epoch, epochs, b + 1, batches, loss, samples_per_s, duration_text(eta_s).c_str(), tty_ ? "" : "\n");
    std::fflush(stderr);
  }
  void line(const std::string& text) {
    if (!enabled_) return;
    std::fprintf(stderr, "%s%s\n", tty_ ? "\r\033[K" : "", text.c_str());
  }

 private:
  bool enabled_, tty_;
  Clock::time_point last_{};
};

struct Validation {
  double loss = kNaN, accuracy = kNaN;
};

Validation validate_model(Model& model, const TrainingData& data, const std::vector<StateRef>& states, int batch,
                          LossKind loss_kind, bool prefetch) {
  Validation v;
  if (states.empty()) return v;
  BatchStream stream(data, states, batch, prefetch);
  Batch b;
  std::vector<float> scratch;
  double loss_sum = 0;
  size_t correct = 0;
  const int classes = model.config().actions;
  while (stream.next(b)) {
    model.forward(b.images.data(), b.tokens, b.layout, b.previous.data());
    scratch.resize(static_cast<size_t>(b.size) * classes);
    const double l = loss_kind == LossKind::huber
                         ? huber_loss(model.probabilities(), b.labels.data(), b.size, classes, scratch.data())
                         : cross_entropy_loss(model.logits(), b.labels.data(), b.size, classes, scratch.data());
    loss_sum += l * b.size;
    const float* p = model.probabilities();
    for (int i = 0; i < b.size; ++i) {
      int best = 0;
      for (int c = 1; c < classes; ++c)
        if (p[i * classes + c] > p[i * classes + best]) best = c;
      correct += best == b.labels[i];
    }
  }
  v.loss = loss_sum / static_cast<double>(states.size());
  v.accuracy = static_cast<double>(correct) / static_cast<double>(states.size());
  return v;
}

bool all_finite(const Model& model) {
  for (const nn::Parameter<float>* p : model.parameters())
    for (float x : p->value)
      if (!std::isfinite(x)) return false;
  return true;
}

RMSPropOptions rmsprop_options(const TrainOptions& o) {
  RMSPropOptions r;
  r.lr = o.lr;
  r.alpha = o.alpha;
  r.eps = o.eps;
  r.momentum = o.momentum;
  r.centered = o.centered;
  return r;
}

// The options a resumed run must share with the checkpoint's for the result to be the
// uninterrupted run's.
void require_same_run(const std::string& path, const TrainOptions& now, const TrainOptions& then) {
  auto differs = [&](const std::string& flag, const std::string& a, const std::string& b) {
    if (a != b)
      throw CheckpointError(path + ": cannot resume with " + flag + " " + a + ": the checkpoint was trained with " +
                            flag + " " + b);
  };
  auto num = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return std::string(buf);
  };
  differs("--model", model_kind_name(now.model), model_kind_name(then.model));
  differs("--seed", std::to_string(now.seed), std::to_string(then.seed));
  differs("--batch", std::to_string(now.batch), std::to_string(then.batch));
  differs("--lr", num(now.lr), num(then.lr));
  differs("--lr-end", num(now.lr_end), num(then.lr_end));
  differs("--alpha", num(now.alpha), num(then.alpha));
  differs("--eps", num(now.eps), num(then.eps));
  differs("--momentum", num(now.momentum), num(then.momentum));
  differs("--centered", now.centered ? "true" : "false", then.centered ? "true" : "false");
  differs("--val-fraction", num(now.val_fraction), num(then.val_fraction));
  differs("--loss", loss_kind_name(now.loss), loss_kind_name(then.loss));
  differs("--mirror", now.mirror ? "true" : "false", then.mirror ? "true" : "false");
  differs("--relabel", num(now.relabel), num(then.relabel));
  differs("--frame-instructions", std::to_string(now.frame_instructions), std::to_string(then.frame_instructions));
  differs("--relabel-draw", relabel_draw_name(now.relabel_draw), relabel_draw_name(then.relabel_draw));
  differs("--previous-action", now.previous_action ? "true" : "false", then.previous_action ? "true" : "false");
  differs("--drop-repeats", now.drop_repeats ? "true" : "false", then.drop_repeats ? "true" : "false");
}

uint64_t init_seed(uint64_t seed) {
  uint64_t x = seed ^ 0x696e6974ull;  // "init"
  return splitmix64(x);
}

}  // namespace

double epoch_lr(const TrainOptions& o, int epoch) {
  if (o.lr_end <= 0 || o.epochs <= 1) return o.lr;
  return o.lr + (o.lr_end - o.lr) * epoch / (o.epochs - 1);
}

void TrainOptions::validate() const {
  require(!data.empty(), "no training data: give at least one dataset folder (--data)");
  require(epochs >= 0, "--epochs must be at least 0, got " + std::to_string(epochs));
  require(batch >= 1, "--batch must be at least 1, got " + std::to_string(batch));
  require(std::isfinite(lr) && lr > 0, "--lr must be a positive number");
  require(std::isfinite(lr_end) && lr_end >= 0, "--lr-end must be a positive number (or 0: a constant --lr)");
  require(std::isfinite(alpha) && alpha >= 0 && alpha < 1, "--alpha must be in [0, 1)");
  require(std::isfinite(eps) && eps > 0, "--eps must be positive");
  require(std::isfinite(momentum) && momentum >= 0, "--momentum must be at least 0");
  require(std::isfinite(val_fraction) && val_fraction >= 0 && val_fraction < 1, "--val-fraction must be in [0, 1)");
  require(threads >= 0, "--threads must be at least 0 (0: every core)");
  require(std::isfinite(relabel) && relabel >= 0 && relabel <= 1, "--relabel must be in [0, 1]");
  require(frame_instructions >= 1, "--frame-instructions must be at least 1, got " + std::to_string(frame_instructions));
  require(!out.empty(), "no output checkpoint (--out)");
  require(resume.empty() || warm_start.empty(), "give --resume or --warm-start, not both");
}

std::string TrainOptions::to_json() const {
  return json({{"data", data},
               {"model", model_kind_name(model)},
               {"epochs", epochs},
               {"batch", batch},
               {"lr", lr},
               {"lr_end", lr_end},
               {"alpha", alpha},
               {"eps", eps},
               {"momentum", momentum},
               {"centered", centered},
               {"val_fraction", val_fraction},
               {"seed", seed},
               {"threads", threads},
               {"loss", loss_kind_name(loss)},
               {"mirror", mirror},
               {"relabel", relabel},
               {"frame_instructions", frame_instructions},
               {"relabel_draw", relabel_draw_name(relabel_draw)},
               {"previous_action", previous_action},
               {"drop_repeats", drop_repeats},
               {"warm_start", warm_start}})
      .dump();
}

TrainOptions TrainOptions::from_json(const std::string& text) {
  TrainOptions o;
  const json j = json::parse(text, nullptr, false);
  if (!j.is_object()) throw std::invalid_argument("training config is not a JSON object");
  try {
    if (j.contains("data")) o.data = j["data"].get<std::vector<std::string>>();
    if (j.contains("model")) o.model = parse_model_kind(j["model"].get<std::string>());
    if (j.contains("epochs")) o.epochs = j["epochs"].get<int>();
    if (j.contains("batch")) o.batch = j["batch"].get<int>();
    if (j.contains("lr")) o.lr = j["lr"].get<double>();
    if (j.contains("lr_end")) o.lr_end = j["lr_end"].get<double>();
    if (j.contains("alpha")) o.alpha = j["alpha"].get<double>();
    if (j.contains("eps")) o.eps = j["eps"].get<double>();
    if (j.contains("momentum")) o.momentum = j["momentum"].get<double>();
    if (j.contains("centered")) o.centered = j["centered"].get<bool>();
    if (j.contains("val_fraction")) o.val_fraction = j["val_fraction"].get<double>();
    if (j.contains("seed")) o.seed = j["seed"].get<uint64_t>();
    if (j.contains("threads")) o.threads = j["threads"].get<int>();
    if (j.contains("loss")) o.loss = parse_loss_kind(j["loss"].get<std::string>());
    if (j.contains("mirror")) o.mirror = j["mirror"].get<bool>();
    if (j.contains("relabel")) o.relabel = j["relabel"].get<double>();
    if (j.contains("frame_instructions")) o.frame_instructions = j["frame_instructions"].get<int>();
    if (j.contains("relabel_draw")) o.relabel_draw = parse_relabel_draw(j["relabel_draw"].get<std::string>());
    if (j.contains("previous_action")) o.previous_action = j["previous_action"].get<bool>();
    if (j.contains("drop_repeats")) o.drop_repeats = j["drop_repeats"].get<bool>();
  } catch (const json::exception& e) {
    throw std::invalid_argument(std::string("training config: ") + e.what());
  }
  return o;
}

namespace {

// Mirroring is a true demonstration only for the direct oracle's labels; a shard records
// which oracle labelled it (config "generation.oracle").
void require_mirror_symmetric_labels(const TrainingData& data) {
  for (const auto& shard : data.shards()) {
    const json config = json::parse(shard.meta().config_json, nullptr, false);
    const json* oracle = nullptr;
    if (config.is_object() && config.contains("generation") && config["generation"].is_object() &&
        config["generation"].contains("oracle"))
      oracle = &config["generation"]["oracle"];
    if (oracle && oracle->is_string() && oracle->get<std::string>() != "oracle-direct")
      throw std::invalid_argument(shard.path() + ": labelled by " + oracle->get<std::string>() +
                                  ", whose labels are not mirror-symmetric: --mirror needs the direct oracle's data");
  }
}

}  // namespace

TrainResult train(const TrainOptions& options) {
  options.validate();
  const int threads = nn::threads_for(options.threads);
  nn::set_threads(threads);
  Progress progress(options.progress);

  TrainingData data(options.data);
  if (options.mirror) require_mirror_symmetric_labels(data);
  DataSplit split = split_by_episode(data, options.val_fraction, options.seed);
  size_t repeats = 0;
  if (options.drop_repeats) {
    const size_t before = split.train.size() + split.validation.size();
    split.train = without_repeats(data, split.train, options.previous_action);
    split.validation = without_repeats(data, split.validation, options.previous_action);
    repeats = before - split.train.size() - split.validation.size();
    progress.line("left out " + std::to_string(repeats) + " of " + std::to_string(before) +
                  " states that repeat an earlier one of their episode");
  }
  std::unique_ptr<Relabels> relabels;
  if (options.relabel > 0 || options.frame_instructions > 1) {
    const auto t0 = Clock::now();
    relabels = std::make_unique<Relabels>(data, threads);
    char line[160];
    std::snprintf(line, sizeof line, "relabelled %zu states: %.2f (instruction, action) choices per state, %s",
                  data.num_states(), relabels->mean_choices(),
                  duration_text(std::chrono::duration<double>(Clock::now() - t0).count()).c_str());
    progress.line(line);
  }
  if (split.train.empty())
    throw std::invalid_argument("no training states: " + std::to_string(data.num_states()) + " states in " +
                                std::to_string(data.num_episodes()) + " episodes, validation fraction " +
                                std::to_string(options.val_fraction));
  TrainResult result;
  result.checkpoint = options.out;
  result.train_states = split.train.size();
  result.validation_states = split.validation.size();
  result.repeats_dropped = repeats;
  {
    std::vector<std::vector<char>> seen(data.shards().size());
    for (size_t s = 0; s < seen.size(); ++s) seen[s].assign(data.shards()[s].episodes().size(), 0);
    for (const StateRef& r : split.validation) seen[r.shard][data.step(r).episode] = 1;
    for (const auto& v : seen)
      for (char c : v) result.validation_episodes += c;
    result.train_episodes = data.num_episodes() - result.validation_episodes;
  }

  ModelConfig mc;
  mc.kind = options.model;
  mc.height = data.height();
  mc.width = data.width();
  mc.vocabulary = static_cast<int>(model_vocabulary().size());
  mc.previous_action = options.previous_action;
  Model model(mc, init_seed(options.seed));
  RMSProp<float> optimiser(model.parameters(), rmsprop_options(options));

  int start_epoch = 0;
  auto check_fits = [&](const std::string& path, const Checkpoint& ckpt) {
    require_model_kind(path, ckpt, model_kind_name(options.model));
    require_image_size(path, ckpt, data.height(), data.width());
  };
  if (!options.resume.empty()) {
    const Checkpoint ckpt = load_checkpoint(options.resume);
    check_fits(options.resume, ckpt);
    require_same_run(options.resume, options, TrainOptions::from_json(ckpt.train_config_json));
    const json state = json::parse(ckpt.trainer_state_json, nullptr, false);
    if (!state.is_object() || !state.contains("data") || !state.contains("history"))
      throw CheckpointError(options.resume + ": checkpoint has no trainer state to resume from");
    if (state["data"] != data_signature(data))
      throw CheckpointError(options.resume + ": cannot resume on other data: the checkpoint was trained on " +
                            std::to_string(state["data"].size()) + " shards (" + state["data"].dump() +
                            "), the data given has " + std::to_string(data.shards().size()));
    load_parameters(options.resume, ckpt, model);
    load_optimizer(options.resume, ckpt, optimiser);
    start_epoch = ckpt.epoch;
    for (const json& e : state["history"]) result.epochs.push_back(epoch_from_json(e));
  } else if (!options.warm_start.empty()) {
    const Checkpoint ckpt = load_checkpoint(options.warm_start);
    check_fits(options.warm_start, ckpt);
    load_parameters(options.warm_start, ckpt, model);
    // Keep the optimiser's running averages when the checkpoint has them for these options.
    bool has_all = true;
    for (const std::string& kind : optimiser.state_kinds()) has_all = has_all && ckpt.optimizer.count(kind);
    if (has_all) load_optimizer(options.warm_start, ckpt, optimiser);
  }

  auto save = [&](int epochs_done) {
    Checkpoint c = make_checkpoint(model, &optimiser);
    c.epoch = epochs_done;
    c.train_config_json = options.to_json();
    json history = json::array();
    for (const auto& e : result.epochs) history.push_back(to_json(e));
    c.trainer_state_json = json({{"seed", options.seed},
                                 {"epochs_done", epochs_done},
                                 {"shuffle", "Fisher-Yates, seeded by (seed, epoch)"},
                                 {"threads", threads},
                                 {"gemm", nn::gemm_backend_name(nn::gemm_backend())},
                                 {"optimizer_steps", optimiser.steps()},
                                 {"train_states", split.train.size()},
                                 {"validation_states", split.validation.size()},
                                 {"data", data_signature(data)},
                                 {"history", history}})
                                .dump();
    save_checkpoint(options.out, c);
  };

  progress.line("training " + model_kind_name(options.model) + " on " + std::to_string(split.train.size()) +
                " states (" + std::to_string(result.train_episodes) + " episodes), validating on " +
                std::to_string(split.validation.size()) + " (" + std::to_string(result.validation_episodes) +
                " episodes); " + std::to_string(data.shards().size()) + " shards, " + std::to_string(data.height()) +
                "x" + std::to_string(data.width()) + ", " + std::to_string(threads) + " threads");
  // The freshly initialised (or warm-started, or resumed) weights, so that --out always holds
  // the last good checkpoint.
  if (options.resume.empty() || options.out != options.resume) save(start_epoch);

  const int batch = static_cast<int>(std::min<size_t>(options.batch, split.train.size()));
  for (int epoch = start_epoch; epoch < options.epochs; ++epoch) {
    const auto t0 = Clock::now();
    optimiser.set_lr(epoch_lr(options, epoch));
    double loss_sum = 0;
    size_t samples = 0;
    {  // The stream's reader thread ends with this scope.
      std::vector<StateRef> order = shuffled(split.train, options.seed, epoch);
      std::vector<uint32_t> choice =
          relabels ? relabel_plan(*relabels, order, options.relabel, options.seed, epoch, options.relabel_draw) : std::vector<uint32_t>{};
      const int extra = options.frame_instructions - 1;
      std::vector<uint32_t> more =
          extra > 0 ? extra_choices(*relabels, order, choice, extra, options.seed, epoch, options.relabel_draw) : std::vector<uint32_t>{};
      BatchStream stream(data, std::move(order), batch, options.prefetch, FrameLayout::hwc,
                         options.mirror ? mirror_plan(split.train.size(), options.seed, epoch) : std::vector<uint8_t>{},
                         relabels.get(), std::move(choice), extra, std::move(more));
      const size_t batches = stream.num_batches();
      Batch b;
      for (size_t i = 0; stream.next(b); ++i) {
        model.zero_grad();
        model.forward(b.images.data(), b.tokens, b.layout, b.previous.data(), b.frame_of);
        const double loss = model.backward(b.labels.data(), options.loss);
        if (options.on_batch) options.on_batch(epoch + 1, i, loss, model);
        if (!std::isfinite(loss)) {
          throw TrainingDiverged("loss is " + std::string(std::isnan(loss) ? "NaN" : "infinite") + " at epoch " +
                                 std::to_string(epoch + 1) + ", batch " + std::to_string(i + 1) +
                                 " (training diverged; try a smaller --lr); " + options.out +
                                 " keeps the checkpoint of epoch " + std::to_string(epoch));
        }
        optimiser.step();
        loss_sum += loss * b.frames;  // progress and rates count states (frames)
        samples += b.frames;
        const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
        const double rate = samples / std::max(elapsed, 1e-9);
        const double remaining = static_cast<double>(split.train.size() - samples) +
                                 static_cast<double>(split.train.size()) * (options.epochs - epoch - 1);
        progress.batch(epoch + 1, options.epochs, i, batches, loss_sum / samples, rate, remaining / rate);
      }
    }
    if (!all_finite(model))
      throw TrainingDiverged("weights became non-finite in epoch " + std::to_string(epoch + 1) +
                             " (training diverged; try a smaller --lr); " + options.out +
                             " keeps the checkpoint of epoch " + std::to_string(epoch));
    EpochReport report;
    report.epoch = epoch + 1;
    report.train_loss = loss_sum / static_cast<double>(samples);
    const double train_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    report.samples_per_second = samples / std::max(train_seconds, 1e-9);
    const Validation v = validate_model(model, data, split.validation, batch, options.loss, options.prefetch);
    report.val_loss = v.loss;
    report.val_accuracy = v.accuracy;
    report.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    result.epochs.push_back(report);
    save(epoch + 1);
    char line[256];
    if (split.validation.empty())
      std::snprintf(line, sizeof line, "epoch %d/%d  train loss %.5f  (no validation set)  %.1f samples/s  %s",
                    report.epoch, options.epochs, report.train_loss, report.samples_per_second,
                    duration_text(report.seconds).c_str());
    else
      std::snprintf(line, sizeof line,
                    "epoch %d/%d  train loss %.5f  val loss %.5f  val accuracy %.4f  %.1f samples/s  %s",
                    report.epoch, options.epochs, report.train_loss, report.val_loss, report.val_accuracy,
                    report.samples_per_second, duration_text(report.seconds).c_str());
    std::string text = line;
    if (options.lr_end > 0) {  // the schedule's rate this epoch
      std::snprintf(line, sizeof line, "  lr %.3g", epoch_lr(options, epoch));
      text += line;
    }
    progress.line(text);
  }
  result.epochs_done = std::max(start_epoch, options.epochs);
  return result;
}

}  // namespace raygate::train
