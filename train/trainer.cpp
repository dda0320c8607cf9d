#include "train/trainer.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "base/mpi_job.hpp"
#include "generator/random.hpp"
#include "train/batch_forward.hpp"
#include "train/batches.hpp"
#include "train/checkpoint.hpp"
#include "train/data_parallel.hpp"
#include "train/episode_batches.hpp"
#include "train/model_state.hpp"
#include "train/nn/gemm.hpp"
#include "train/nn/threads.hpp"
#include "train/recurrent_model.hpp"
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

template <class Net>
bool all_finite(const Net& model) {
  for (const nn::Parameter<float>* p : model.parameters())
    for (float x : p->value)
      if (!std::isfinite(x)) return false;
  return true;
}

RMSPropOptions rmsprop_options(const TrainConfig& c) {
  RMSPropOptions r;
  r.lr = c.lr;
  r.alpha = c.alpha;
  r.eps = c.eps;
  return r;
}

// The options a resumed run must share with the checkpoint's for the result to be the
// uninterrupted run's: every setting but epochs (a resume may extend the run), model and seed.
void require_same_run(const std::string& path, const TrainOptions& now, const TrainOptions& then) {
  auto differs = [&](const std::string& flag, const json& a, const json& b) {
    if (a != b)
      throw CheckpointError(path + ": cannot resume with " + flag + " " + a.dump() + ": the checkpoint was trained with " +
                            flag + " " + b.dump());
  };
  differs("--model", model_kind_name(now.model), model_kind_name(then.model));
  differs("--seed", now.seed, then.seed);
  const json a = now.config.to_json(), b = then.config.to_json();
  for (const auto& [key, value] : a.items())
    if (key != "epochs") differs(flag_of(key), value, b.at(key));
}

uint64_t init_seed(uint64_t seed) {
  uint64_t x = seed ^ 0x696e6974ull;  // "init"
  return splitmix64(x);
}

}  // namespace

void TrainOptions::validate() const {
  require(!data.empty(), "no training data: give at least one dataset folder (--data)");
  config.validate();
  if (is_recurrent(model)) config.require_whole_episodes();
  require(threads >= 0, "--threads must be at least 0 (0: every core)");
  require(!out.empty(), "no output checkpoint (--out)");
  require(resume.empty() || warm_start.empty(), "give --resume or --warm-start, not both");
  if (!encoder_from.empty()) {
    require(is_recurrent(model), "--encoder-from is for --model ga-lstm (it copies a ga network's encoder into it)");
    require(warm_start.empty(), "give --encoder-from or --warm-start, not both");
  }
}

std::string TrainOptions::to_json() const {
  json j = {{"schema", kRecordSchema}, {"data", data},         {"model", model_kind_name(model)},
            {"seed", seed},            {"threads", threads}, {"warm_start", warm_start},
            {"settings", config.to_json()}};
  if (!encoder_from.empty()) j["encoder_from"] = encoder_from;
  return j.dump();
}

TrainOptions TrainOptions::from_json(const std::string& text) {
  TrainOptions o;
  const json j = json::parse(text, nullptr, false);
  if (!j.is_object()) throw std::invalid_argument("training config is not a JSON object");
  try {
    const int schema = j.value("schema", 1);
    if (schema > kRecordSchema)
      throw std::invalid_argument("training config schema " + std::to_string(schema) + " is newer than this raygate's " +
                                  std::to_string(kRecordSchema));
    if (j.contains("data")) o.data = j["data"].get<std::vector<std::string>>();
    if (j.contains("model")) o.model = parse_model_kind(j["model"].get<std::string>());
    if (j.contains("seed")) o.seed = j["seed"].get<uint64_t>();
    if (j.contains("threads")) o.threads = j["threads"].get<int>();
    if (j.contains("warm_start")) o.warm_start = j["warm_start"].get<std::string>();
    if (j.contains("encoder_from")) o.encoder_from = j["encoder_from"].get<std::string>();
    o.config = TrainConfig::from_json(schema == 1 ? migrate_v1_settings(j) : j.at("settings"), TrainConfig());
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
                                  ", whose labels are not mirror-symmetric: mirroring (on by default) needs the direct oracle's data; give --no-mirror");
  }
}

// The states a run trains and validates on, and the relabelled choices it draws from.
struct Prepared {
  explicit Prepared(const std::vector<std::string>& dirs) : data(dirs) {}
  TrainingData data;
  DataSplit split;
  std::unique_ptr<Relabels> relabels;
  // The recurrent network trains on whole episodes: the split's states grouped into them.
  bool episodes = false;
  std::vector<std::vector<StateRef>> train_episodes, validation_episodes;
};

// Step 1: the data, its split by episode, repeats left out, relabelled choices.
std::unique_ptr<Prepared> prepare_data(const TrainOptions& options, int threads, Progress& progress,
                                       TrainResult& result) {
  const TrainConfig& c = options.config;
  auto p = std::make_unique<Prepared>(options.data);
  const TrainingData& data = p->data;
  if (c.mirror) require_mirror_symmetric_labels(data);
  p->split = split_by_episode(data, c.val_fraction, options.seed);
  DataSplit& split = p->split;
  if (c.drop_repeats) {
    const size_t before = split.train.size() + split.validation.size();
    split.train = without_repeats(data, split.train);
    split.validation = without_repeats(data, split.validation);
    result.repeats_dropped = before - split.train.size() - split.validation.size();
    progress.line("left out " + std::to_string(result.repeats_dropped) + " of " + std::to_string(before) +
                  " states that repeat an earlier one of their episode");
  }
  if (c.relabel > 0 || c.frame_instructions > 1) {
    const auto t0 = Clock::now();
    p->relabels = std::make_unique<Relabels>(data, threads);
    char line[160];
    std::snprintf(line, sizeof line, "relabelled %zu states: %.2f (instruction, action) choices per state, %s",
                  data.num_states(), p->relabels->mean_choices(),
                  duration_text(std::chrono::duration<double>(Clock::now() - t0).count()).c_str());
    progress.line(line);
  }
  if (is_recurrent(options.model)) {
    p->episodes = true;
    p->train_episodes = episodes_of(data, split.train);
    p->validation_episodes = episodes_of(data, split.validation);
  }
  if (split.train.empty())
    throw std::invalid_argument("no training states: " + std::to_string(data.num_states()) + " states in " +
                                std::to_string(data.num_episodes()) + " episodes, validation fraction " +
                                std::to_string(c.val_fraction));
  result.checkpoint = options.out;
  result.train_states = split.train.size();
  result.validation_states = split.validation.size();
  std::vector<std::vector<char>> seen(data.shards().size());
  for (size_t s = 0; s < seen.size(); ++s) seen[s].assign(data.shards()[s].episodes().size(), 0);
  for (const StateRef& r : split.validation) seen[r.shard][data.step(r).episode] = 1;
  for (const auto& v : seen)
    for (char k : v) result.validation_episodes += k;
  result.train_episodes = data.num_episodes() - result.validation_episodes;
  return p;
}

// Each rank validates its piece of every batch; the sums are the whole job's.
template <class Net>
Validation validate_model(Net& model, const Prepared& p, int batch, LossKind loss_kind, bool prefetch,
                          DataParallel& parallel) {
  Validation v;
  const std::vector<StateRef>& states = p.split.validation;
  if (states.empty()) return v;
  BatchPlan plan;
  if (p.episodes) plan = episode_plan(p.validation_episodes, batch, false, false, 0, 0);
  else plan.states = states;
  plan.batch_size = batch;
  plan.prefetch = prefetch;
  plan.part = mpi::job().rank;
  plan.parts = mpi::job().size;
  BatchStream stream(p.data, std::move(plan));
  Batch b;
  std::vector<float> scratch;
  double loss_sum = 0;
  size_t correct = 0;
  const int classes = model.config().actions;
  while (stream.next(b)) {
    if (b.size == 0) continue;
    forward(model, b);
    scratch.resize(static_cast<size_t>(b.size) * classes);
    const double l = loss_kind == LossKind::huber
                         ? huber_loss(model.probabilities(), b.labels.data(), b.size, classes, scratch.data())
                         : cross_entropy_loss(model.logits(), b.labels.data(), b.size, classes, scratch.data());
    loss_sum += l * b.size;
    const float* probabilities = model.probabilities();
    for (int i = 0; i < b.size; ++i) {
      int best = 0;
      for (int c = 1; c < classes; ++c)
        if (probabilities[i * classes + c] > probabilities[i * classes + best]) best = c;
      correct += best == b.labels[i];
    }
  }
  std::vector<double> sums{loss_sum, static_cast<double>(correct)};
  parallel.sum(sums);
  v.loss = sums[0] / static_cast<double>(states.size());
  v.accuracy = sums[1] / static_cast<double>(states.size());
  return v;
}

// Step 2: weights and optimiser state from --resume or --warm-start, or a fresh network
// with --encoder-from's encoder; returns the epochs done.
template <class Net>
int restore(const TrainOptions& options, const TrainingData& data, Net& model, RMSProp<float>& optimiser,
            TrainResult& result) {
  auto check_fits = [&](const std::string& path, const Checkpoint& ckpt) {
    require_model_kind(path, ckpt, model_kind_name(options.model));
    require_image_size(path, ckpt, data.height(), data.width());
  };
  if (!options.resume.empty()) {
    const Checkpoint ckpt = load_checkpoint(options.resume);
    check_fits(options.resume, ckpt);
    TrainOptions then;
    try {
      then = TrainOptions::from_json(ckpt.train_config_json);
    } catch (const std::exception& e) {
      throw CheckpointError(options.resume + ": " + e.what());
    }
    require_same_run(options.resume, options, then);
    const json state = json::parse(ckpt.trainer_state_json, nullptr, false);
    if (!state.is_object() || !state.contains("data") || !state.contains("history"))
      throw CheckpointError(options.resume + ": checkpoint has no trainer state to resume from");
    if (state["data"] != data_signature(data))
      throw CheckpointError(options.resume + ": cannot resume on other data: the checkpoint was trained on " +
                            std::to_string(state["data"].size()) + " shards (" + state["data"].dump() +
                            "), the data given has " + std::to_string(data.shards().size()));
    load_parameters(options.resume, ckpt, model);
    load_optimizer(options.resume, ckpt, optimiser);
    for (const json& e : state["history"]) result.epochs.push_back(epoch_from_json(e));
    return ckpt.epoch;
  }
  if (!options.warm_start.empty()) {
    const Checkpoint ckpt = load_checkpoint(options.warm_start);
    check_fits(options.warm_start, ckpt);
    load_parameters(options.warm_start, ckpt, model);
    // Keep the optimiser's running averages when the checkpoint has them for these options.
    bool has_all = true;
    for (const std::string& kind : optimiser.state_kinds()) has_all = has_all && ckpt.optimizer.count(kind);
    if (has_all) load_optimizer(options.warm_start, ckpt, optimiser);
  }
  if constexpr (std::is_same_v<Net, RecurrentModel>) {
    if (!options.encoder_from.empty()) load_encoder(options.encoder_from, load_checkpoint(options.encoder_from), model);
  }
  return 0;
}

// Step 3: one epoch over the training states (the recurrent network's: whole episodes), in
// its seeded order; returns the mean loss and the states seen.
template <class Net>
std::pair<double, size_t> train_epoch(const TrainOptions& options, const Prepared& p, int epoch, int batch,
                                      Net& model, RMSProp<float>& optimiser, DataParallel& parallel,
                                      Progress& progress) {
  const TrainConfig& c = options.config;
  const size_t states = p.split.train.size();
  const auto t0 = Clock::now();
  BatchPlan plan;
  if (p.episodes) {
    plan = episode_plan(p.train_episodes, batch, true, c.mirror, options.seed, epoch);
  } else {
    plan.states = shuffled(p.split.train, options.seed, epoch);
    if (c.mirror) plan.mirrored = mirror_plan(states, options.seed, epoch);
  }
  plan.batch_size = batch;
  plan.prefetch = options.prefetch;
  plan.part = mpi::job().rank;
  plan.parts = mpi::job().size;
  if (p.relabels) {
    plan.relabels = p.relabels.get();
    plan.relabel_choice =
        p.episodes ? episode_relabel_plan(*p.relabels, plan.states, plan.episode_lengths, c.relabel, options.seed, epoch)
                   : relabel_plan(*p.relabels, plan.states, c.relabel, options.seed, epoch);
    plan.extra = c.frame_instructions - 1;
    if (plan.extra > 0)
      plan.extra_choice = extra_choices(*p.relabels, plan.states, plan.relabel_choice, plan.extra, options.seed, epoch);
  }
  BatchStream stream(p.data, std::move(plan));  // its reader thread ends with this function
  const size_t batches = stream.num_batches();
  double loss_sum = 0;
  size_t samples = 0;
  Batch b;
  for (size_t i = 0; stream.next(b); ++i) {
    model.zero_grad();
    double loss = 0;  // this rank's piece's mean (a piece may be empty)
    if (b.size > 0) {
      forward(model, b);
      loss = model.backward(b.labels.data(), c.loss);
    }
    if constexpr (std::is_same_v<Net, Model>)
      if (options.on_batch) options.on_batch(epoch + 1, i, loss, model);
    if (parallel.active()) {  // the whole batch's gradient and loss, on every rank
      parallel.sum_gradients(b.size, b.whole_size);
      std::vector<double> sums{loss * b.size};
      parallel.sum(sums);
      loss = sums[0] / b.whole_size;
    }
    if (!std::isfinite(loss)) {
      throw TrainingDiverged("loss is " + std::string(std::isnan(loss) ? "NaN" : "infinite") + " at epoch " +
                             std::to_string(epoch + 1) + ", batch " + std::to_string(i + 1) +
                             " (training diverged; try a smaller --lr); " + options.out +
                             " keeps the checkpoint of epoch " + std::to_string(epoch));
    }
    optimiser.step();
    loss_sum += loss * b.whole_frames;  // progress and rates count states (frames)
    samples += b.whole_frames;
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    const double rate = samples / std::max(elapsed, 1e-9);
    const double remaining =
        static_cast<double>(states - samples) + static_cast<double>(states) * (c.epochs - epoch - 1);
    progress.batch(epoch + 1, c.epochs, i, batches, loss_sum / samples, rate, remaining / rate);
  }
  if (!all_finite(model))
    throw TrainingDiverged("weights became non-finite in epoch " + std::to_string(epoch + 1) +
                           " (training diverged; try a smaller --lr); " + options.out +
                           " keeps the checkpoint of epoch " + std::to_string(epoch));
  return {loss_sum / static_cast<double>(samples), samples};
}

std::string epoch_line(const EpochReport& r, int epochs, bool validated) {
  char line[256];
  if (!validated)
    std::snprintf(line, sizeof line, "epoch %d/%d  train loss %.5f  (no validation set)  %.1f samples/s  %s", r.epoch,
                  epochs, r.train_loss, r.samples_per_second, duration_text(r.seconds).c_str());
  else
    std::snprintf(line, sizeof line, "epoch %d/%d  train loss %.5f  val loss %.5f  val accuracy %.4f  %.1f samples/s  %s",
                  r.epoch, epochs, r.train_loss, r.val_loss, r.val_accuracy, r.samples_per_second,
                  duration_text(r.seconds).c_str());
  if (!mpi::job().parallel()) return line;
  char share[96];
  const double seconds = std::max(r.seconds, 1e-9);
  std::snprintf(share, sizeof share, "  (allreduce %.1f%%, waiting for other ranks %.1f%%)",
                100 * r.allreduce_seconds / seconds, 100 * r.wait_seconds / seconds);
  return line + std::string(share);
}

// A freshly initialised network for the data's frames.
template <class Net>
std::unique_ptr<Net> new_network(const TrainOptions& options, const TrainingData& data);
template <>
std::unique_ptr<Model> new_network(const TrainOptions& options, const TrainingData& data) {
  ModelConfig mc;
  mc.kind = options.model;
  mc.height = data.height();
  mc.width = data.width();
  mc.vocabulary = static_cast<int>(model_vocabulary().size());
  return std::make_unique<Model>(mc, init_seed(options.seed));
}
template <>
std::unique_ptr<RecurrentModel> new_network(const TrainOptions& options, const TrainingData& data) {
  RecurrentConfig rc;
  rc.height = data.height();
  rc.width = data.width();
  rc.vocabulary = static_cast<int>(model_vocabulary().size());
  return std::make_unique<RecurrentModel>(rc, init_seed(options.seed));
}

template <class Net>
TrainResult train_network(const TrainOptions& options) {
  const TrainConfig& c = options.config;
  const int threads = nn::threads_for(options.threads);
  nn::set_threads(threads);
  const mpi::Job& job = mpi::job();
  Progress progress(options.progress && job.rank == 0);
  TrainResult result;
  const std::unique_ptr<Prepared> prepared = prepare_data(options, threads, progress, result);
  const TrainingData& data = prepared->data;
  const DataSplit& split = prepared->split;

  const std::unique_ptr<Net> network = new_network<Net>(options, data);
  Net& model = *network;
  DataParallel parallel(model.parameters());
  // Every rank must train the same run on the same data (a folder that is not shared
  // could hold other shards on another machine).
  parallel.require_same_options(options.to_json() + data_signature(data).dump());
  RMSProp<float> optimiser(model.parameters(), rmsprop_options(c));
  const int start_epoch = restore(options, data, model, optimiser, result);
  optimiser.set_lr(c.lr);  // a warm start's checkpoint may have run at another rate

  auto save = [&](int epochs_done) {
    if (job.rank != 0) return;  // the ranks' weights are the same (checked after every epoch)
    Checkpoint ckpt = make_checkpoint(model, &optimiser);
    ckpt.epoch = epochs_done;
    ckpt.train_config_json = options.to_json();
    json history = json::array();
    for (const auto& e : result.epochs) history.push_back(to_json(e));
    ckpt.trainer_state_json = json({{"seed", options.seed},
                                    {"epochs_done", epochs_done},
                                    {"shuffle", "Fisher-Yates, seeded by (seed, epoch)"},
                                    {"threads", threads},
                                    {"ranks", job.size},
                                    {"gemm", nn::gemm_backend_name(nn::gemm_backend())},
                                    {"optimizer_steps", optimiser.steps()},
                                    {"train_states", split.train.size()},
                                    {"validation_states", split.validation.size()},
                                    {"data", data_signature(data)},
                                    {"history", history}})
                                   .dump();
    save_checkpoint(options.out, ckpt);
  };

  progress.line("training " + model_kind_name(options.model) + " on " + std::to_string(split.train.size()) +
                " states (" + std::to_string(result.train_episodes) + " episodes), validating on " +
                std::to_string(split.validation.size()) + " (" + std::to_string(result.validation_episodes) +
                " episodes); " + std::to_string(data.shards().size()) + " shards, " + std::to_string(data.height()) +
                "x" + std::to_string(data.width()) + ", " + std::to_string(threads) + " threads" +
                (job.parallel() ? " on each of " + std::to_string(job.size) + " ranks" : ""));
  // The freshly initialised (or warm-started, or resumed) weights, so that --out always holds
  // the last good checkpoint.
  if (options.resume.empty() || options.out != options.resume) save(start_epoch);

  const int batch = static_cast<int>(std::min<size_t>(c.batch, split.train.size()));
  for (int epoch = start_epoch; epoch < c.epochs; ++epoch) {
    const auto t0 = Clock::now();
    EpochReport report;
    report.epoch = epoch + 1;
    const double allreduce_before = parallel.seconds(), wait_before = parallel.wait_seconds();
    const auto [loss, samples] = train_epoch(options, *prepared, epoch, batch, model, optimiser, parallel, progress);
    report.train_loss = loss;
    report.samples_per_second = samples / std::max(std::chrono::duration<double>(Clock::now() - t0).count(), 1e-9);
    const Validation v = validate_model(model, *prepared, batch, c.loss, options.prefetch, parallel);
    parallel.require_same_weights(optimiser, epoch + 1);
    report.val_loss = v.loss;
    report.val_accuracy = v.accuracy;
    report.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    report.allreduce_seconds = parallel.seconds() - allreduce_before;
    report.wait_seconds = parallel.wait_seconds() - wait_before;
    result.epochs.push_back(report);
    save(epoch + 1);
    progress.line(epoch_line(report, c.epochs, !split.validation.empty()));
  }
  result.epochs_done = std::max(start_epoch, c.epochs);
  result.ranks = job.size;
  mpi::barrier();  // rank 0's last checkpoint is in place before any rank goes on
  return result;
}

}  // namespace

TrainResult train(const TrainOptions& options) {
  options.validate();
  return is_recurrent(options.model) ? train_network<RecurrentModel>(options) : train_network<Model>(options);
}

}  // namespace raygate::train
