// The BC/DAgger loop over the generator's recorder and the trainer, with a state file that
// makes every finished round durable.
#include "train/dagger.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>

#include "base/atomic_file.hpp"
#include "base/mpi_job.hpp"
#include "dataset/shard.hpp"
#include "generator/recorder.hpp"
#include "generator/seeds.hpp"
#include "oracle/oracle.hpp"
#include "train/checkpoint.hpp"
#include "train/learned_policy.hpp"
#include "train/nn/gemm.hpp"
#include "train/nn/threads.hpp"
#include "train/trainer.hpp"

namespace raygate::train {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

void say(bool on, const std::string& text) {
  if (on) std::fprintf(stderr, "dagger: %s\n", text.c_str());
}

std::string fixed(double v, int decimals) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

fs::path state_path(const std::string& run_dir) { return fs::path(run_dir) / "state.json"; }
fs::path round_checkpoint(const std::string& run_dir, int r) {
  return fs::path(run_dir) / ("round-" + std::to_string(r) + ".h5");
}

json curve_json(const std::vector<RoundRecord>& rounds) {
  json curve = json::array();
  for (const RoundRecord& r : rounds) {
    json point = {{"round", r.round}, {"beta", r.beta}};
    if (r.eval.is_object())
      for (const char* k : {"accuracy", "ci_low", "ci_high", "episodes", "mean_length"})
        if (r.eval.contains(k)) point[k] = r.eval[k];
    curve.push_back(point);
  }
  return curve;
}

void write_state(const DaggerOptions& o, const std::vector<RoundRecord>& rounds, bool finished) {
  json records = json::array();
  for (const RoundRecord& r : rounds) records.push_back(to_json(r));
  json state = {{"schema", kRecordSchema}, {"options", o.to_json()}, {"rounds", records}, {"finished", finished}};
  // curve.json first: once state.json lists a round, the curve has it too.
  write_file_atomically(fs::path(o.out_dir) / "curve.json", curve_json(rounds).dump(2) + "\n");
  write_file_atomically(state_path(o.out_dir), state.dump(2) + "\n");
}

// Copies round 1 (shard, then checkpoint) from the BC run `o.first_round_from` when that run
// has the same options apart from the algorithm, has finished round 1 at this run's thread
// count, and its round-1 shard has the name this run would give its own (the same maps,
// labeller and beta). Returns why it did not ("" when it did).
std::string copy_bc_first_round(const DaggerOptions& o, const std::string& shard, const std::string& checkpoint) {
  const fs::path from(o.first_round_from);
  if (!fs::exists(state_path(from.string()))) return "it has no " + state_path(from.string()).string();
  DaggerOptions bc = o;
  bc.algo = ImitationAlgo::bc;
  std::ifstream in(state_path(from.string()));
  const json state = json::parse(in, nullptr, false);
  if (state.is_discarded() || !state.contains("options")) return "its state file is unreadable";
  try {
    if (migrate_options_record(state.at("options")) != bc.to_json()) return "its options are not these with algo bc";
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  const json rounds = state.value("rounds", json::array());
  const fs::path bc_shard = from / "data" / fs::path(shard).filename();
  const fs::path bc_checkpoint = round_checkpoint(from.string(), 1);
  const std::vector<std::string> bc_shards = rounds.empty() ? std::vector<std::string>() : round_from_json(rounds[0]).shards;
  if (bc_shards.size() != 1 || fs::path(bc_shards.front()).filename() != bc_shard.filename() ||
      !fs::exists(bc_shard) || !fs::exists(bc_checkpoint))
    return "it has not finished round 1";
  // Training is bitwise reproducible per thread count and GEMM kernel only (checkpoints from
  // before the kernel was recorded were all Eigen's).
  const int threads = nn::threads_for(o.threads);
  const json trained = json::parse(load_checkpoint_header(bc_checkpoint.string()).trainer_state_json, nullptr, false);
  if (trained.is_discarded() || trained.value("threads", 0) != threads)
    return "it trained at another thread count";
  const std::string gemm = nn::gemm_backend_name(nn::gemm_backend());
  if (trained.value("gemm", std::string("eigen")) != gemm) return "it trained with another GEMM kernel than " + gemm;
  // Shard first: a kill between the two leaves a run that trains round 1 from the shard.
  copy_file_atomically(bc_shard, shard);
  copy_file_atomically(bc_checkpoint, checkpoint);
  return "";
}

}  // namespace

ImitationAlgo parse_imitation_algo(const std::string& s) {
  if (s == "bc") return ImitationAlgo::bc;
  if (s == "dagger") return ImitationAlgo::dagger;
  throw std::invalid_argument("unknown algorithm '" + s + "' (expected bc or dagger)");
}

std::string algo_name(ImitationAlgo a) { return a == ImitationAlgo::bc ? "bc" : "dagger"; }

double round_beta(ImitationAlgo algo, int round, int rounds) {
  if (rounds < 1 || round < 1 || round > rounds)
    throw std::invalid_argument("round " + std::to_string(round) + " is outside 1.." + std::to_string(rounds));
  if (algo == ImitationAlgo::bc || rounds == 1) return 1.0;
  return 1.0 - static_cast<double>(round - 1) / (rounds - 1);
}

uint64_t round_run_seed(uint64_t seed, int round) {
  return (seed + static_cast<uint64_t>(round) * 0x9E3779B9ull) & 0xFFFFFFFFull;
}

void DaggerOptions::validate() const {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument(what);
  };
  require(rounds >= 1, "--rounds must be at least 1, got " + std::to_string(rounds));
  require(episodes_per_round >= 1 && static_cast<uint64_t>(episodes_per_round) <= kMaxEpisodesPerRun,
          "--episodes-per-round must be in [1, 2^24], got " + std::to_string(episodes_per_round));
  require(seed < (uint64_t{1} << 32), "--seed must be below 2^32");
  parse_oracle_variant(oracle);  // throws for an unknown variant
  train.validate();
  if (train.mirror && oracle != "direct")
    throw SettingError("mirror", " needs the direct oracle: the scan oracle always turns left to search, which a "
                                 "mirror would contradict; give --no-mirror");
  require(threads >= 0, "--threads must be at least 0 (0: every core)");
  require(!out_dir.empty(), "no run folder given (--out)");
  require(encoder_from.empty() || is_recurrent(model),
          "--encoder-from is for --model ga-lstm (it copies a ga network's encoder into it)");
  require(encoder_from.empty() || warm_start.empty(), "give --encoder-from or --warm-start, not both");
  env.validate();
}

json DaggerOptions::to_json() const {
  json j = {{"schema", kRecordSchema}, {"algo", algo_name(algo)}, {"model", model_kind_name(model)},
            {"mode", to_string(mode)}, {"rounds", rounds}, {"episodes_per_round", episodes_per_round},
            {"seed", seed}, {"oracle", oracle}, {"env", env.to_json()}, {"settings", train.to_json()}};
  // Absent when not given, as in earlier records.
  if (!encoder_from.empty()) j["encoder_from"] = encoder_from;
  if (!warm_start.empty()) j["warm_start"] = warm_start;
  return j;
}

json migrate_options_record(const json& recorded) {
  if (!recorded.is_object()) throw std::invalid_argument("run options are not a JSON object");
  const int schema = recorded.value("schema", 1);
  if (schema > kRecordSchema)
    throw std::invalid_argument("run options of schema " + std::to_string(schema) + ", newer than this raygate's " +
                                std::to_string(kRecordSchema));
  if (schema == kRecordSchema) return recorded;
  json v2 = {{"schema", kRecordSchema}};
  for (const char* key : {"algo", "model", "mode", "rounds", "episodes_per_round", "seed", "oracle", "env"})
    if (recorded.contains(key)) v2[key] = recorded.at(key);
  v2["settings"] = migrate_v1_settings(recorded);
  return v2;
}

json to_json(const RoundRecord& r) {
  json j = {{"round", r.round}, {"beta", r.beta}, {"run_seed", r.run_seed}};
  // One shard keeps the record of a one-process run as it always was.
  if (r.shards.size() == 1) j["shard"] = r.shards.front();
  else j["shards"] = r.shards;
  j.update(json{{"checkpoint", r.checkpoint}, {"episodes", r.episodes}, {"states", r.states},
          {"oracle_steps", r.oracle_steps}, {"learner_steps", r.learner_steps}, {"successes", r.successes},
          {"train_loss", r.train_loss}, {"val_accuracy", r.val_accuracy},
          {"samples_per_second", r.samples_per_second}, {"eval", r.eval}, {"seconds", r.seconds}});
  return j;
}

RoundRecord round_from_json(const json& j) {
  RoundRecord r;
  r.round = j.at("round").get<int>();
  r.beta = j.at("beta").get<double>();
  r.run_seed = j.at("run_seed").get<uint64_t>();
  r.shards = j.contains("shards") ? j.at("shards").get<std::vector<std::string>>()
                                  : std::vector<std::string>{j.at("shard").get<std::string>()};
  r.checkpoint = j.at("checkpoint").get<std::string>();
  r.episodes = j.at("episodes").get<uint64_t>();
  r.states = j.at("states").get<uint64_t>();
  r.oracle_steps = j.at("oracle_steps").get<uint64_t>();
  r.learner_steps = j.at("learner_steps").get<uint64_t>();
  r.successes = j.at("successes").get<uint64_t>();
  // NaN (no validation set) is stored as null.
  auto number = [&](const char* k) { return j.at(k).is_number() ? j.at(k).get<double>() : std::nan(""); };
  r.train_loss = number("train_loss");
  r.val_accuracy = number("val_accuracy");
  r.samples_per_second = number("samples_per_second");
  r.eval = j.at("eval");
  r.seconds = j.at("seconds").get<double>();
  return r;
}

DaggerResult read_dagger_state(const std::string& run_dir) {
  DaggerResult result;
  const fs::path path = state_path(run_dir);
  if (!fs::exists(path)) return result;
  try {
    std::ifstream in(path);
    const json state = json::parse(in);
    // Version 1 named its version "format".
    const int schema = state.contains("schema") ? state.at("schema").get<int>() : state.at("format").get<int>();
    if (schema > kRecordSchema)
      throw std::runtime_error("state schema " + std::to_string(schema) + " is newer than this raygate's " +
                               std::to_string(kRecordSchema));
    for (const json& r : state.at("rounds")) result.rounds.push_back(round_from_json(r));
    if (state.at("finished").get<bool>()) result.final_checkpoint = (fs::path(run_dir) / "final.h5").string();
  } catch (const std::exception& e) {
    throw std::runtime_error(path.string() + ": unreadable run state: " + e.what());
  }
  result.resumed_from = static_cast<int>(result.rounds.size());
  return result;
}

DaggerResult run_dagger(const DaggerOptions& options, const RoundEvaluator& evaluate) {
  options.validate();
  const mpi::Job& job = mpi::job();
  DaggerOptions o = options;
  o.progress = o.progress && job.rank == 0;
  if (job.parallel()) o.first_round_from.clear();  // the table's shortcut; the table runs as one process
  const fs::path run_dir(o.out_dir);
  const fs::path data_dir = run_dir / "data";
  fs::create_directories(data_dir);

  DaggerResult result = read_dagger_state(o.out_dir);
  if (fs::exists(state_path(o.out_dir))) {
    std::ifstream in(state_path(o.out_dir));
    const json recorded = json::parse(in).at("options");
    json then;
    try {
      then = migrate_options_record(recorded);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(state_path(o.out_dir).string() + ": " + e.what());
    }
    if (then != o.to_json())
      throw std::runtime_error(o.out_dir + " holds a run with other options (" + then.dump() +
                               "); give another --out or the same options to resume it");
  }
  const std::string final_path = (run_dir / "final.h5").string();
  if (!result.final_checkpoint.empty() && fs::exists(final_path)) {
    say(o.progress, o.out_dir + ": all " + std::to_string(o.rounds) + " rounds already finished");
    return result;
  }
  if (result.rounds.empty()) {  // round 1's start, refused before anything is generated
    if (!o.warm_start.empty())
      require_model_kind(o.warm_start, load_checkpoint_header(o.warm_start), model_kind_name(o.model));
    if (!o.encoder_from.empty())
      require_model_kind(o.encoder_from, load_checkpoint_header(o.encoder_from),
                         model_kind_name(ModelKind::gated_attention));
  }
  if (result.resumed_from > 0)
    say(o.progress, "resuming " + o.out_dir + " after round " + std::to_string(result.resumed_from) + " of " +
                        std::to_string(o.rounds));

  Oracle oracle(o.env, parse_oracle_variant(o.oracle));
  for (int r = result.resumed_from + 1; r <= o.rounds; ++r) {
    mpi::barrier();  // rank 0 has evaluated and recorded the previous round
    const auto start = Clock::now();
    RoundRecord rec;
    rec.round = r;
    rec.beta = round_beta(o.algo, r, o.rounds);
    rec.run_seed = round_run_seed(o.seed, r);
    rec.checkpoint = round_checkpoint(o.out_dir, r).string();
    const std::string previous = r > 1 ? round_checkpoint(o.out_dir, r - 1).string() : std::string();
    const std::string head = "round " + std::to_string(r) + "/" + std::to_string(o.rounds) + " (" +
                             algo_name(o.algo) + " " + model_kind_name(o.model) + " " + to_string(o.mode) +
                             ", beta " + fixed(rec.beta, 3) + ")";

    // 1-2. The round's shard: reused when a killed attempt already committed it.
    GenerateOptions g;
    g.config = o.env;
    g.mode = o.mode;
    g.split = Split::Train;
    g.episodes = static_cast<uint64_t>(o.episodes_per_round);
    g.seed = rec.run_seed;
    g.out_dir = data_dir.string();
    g.oracle = o.oracle;
    g.threads = o.threads;
    g.progress = o.progress;
    std::unique_ptr<LearnedPolicy> learner;
    if (rec.beta < 1) learner = load_learned_policy(previous, o.threads, ActionChoice::greedy);
    // Each rank's contiguous share of the episodes (episode i keeps its seed), as generate.
    GenerateOptions mine = g;
    for (int k = 0; k < job.size; ++k) {
      GenerateOptions share = g;
      const mpi::Share part = mpi::share_of(g.episodes, k, job.size);
      share.first_episode = part.first;
      share.episodes = part.count;
      if (k == job.rank) mine = share;
      if (part.count > 0)
        rec.shards.push_back(
            (data_dir / shard_file_name(share, generation_config_json(share, oracle, learner.get(), rec.beta, r), r))
                .string());
    }
    const std::string my_shard = mine.episodes > 0 ? rec.shards.at(static_cast<size_t>(job.rank)) : std::string();
    if (r == 1 && rec.beta == 1 && o.algo == ImitationAlgo::dagger && !o.first_round_from.empty() &&
        !fs::exists(my_shard) && !fs::exists(rec.checkpoint)) {
      const std::string why_not = copy_bc_first_round(o, my_shard, rec.checkpoint);
      say(o.progress, head + (why_not.empty() ? ": the same as BC's round 1, copied from " + o.first_round_from
                                              : ": not copying round 1 from " + o.first_round_from + ": " + why_not));
    }
    if (my_shard.empty()) {
      // More ranks than episodes: this rank records nothing.
    } else if (fs::exists(my_shard)) {
      say(o.progress, head + ": reusing " + my_shard);
    } else {
      say(o.progress, head + ": generating " + std::to_string(o.episodes_per_round) + " episodes" +
                          (job.parallel() ? " on " + std::to_string(job.size) + " ranks" : ""));
      const GenerateSummary s = record_shard(mine, oracle, learner.get(), rec.beta, r);
      if (s.shard != my_shard) throw std::logic_error("recorder wrote " + s.shard + ", expected " + my_shard);
    }
    learner.reset();
    mpi::barrier();  // every rank's shard is in place before any rank reads them
    for (const std::string& path : rec.shards) {
      dataset::ShardReader shard(path);
      rec.episodes += shard.episodes().size();
      rec.states += shard.num_steps();
      for (const dataset::StepRecord& s : shard.steps())
        (s.actor == static_cast<uint8_t>(dataset::Actor::Oracle) ? rec.oracle_steps : rec.learner_steps) += 1;
      for (const dataset::EpisodeRecord& e : shard.episodes()) rec.successes += e.outcome == "success";
    }
    say(o.progress, head + ": " + std::to_string(rec.episodes) + " episodes, " + std::to_string(rec.states) +
                        " states (" + std::to_string(rec.oracle_steps) + " oracle, " +
                        std::to_string(rec.learner_steps) + " learner steps), " + std::to_string(rec.successes) +
                        " successes");

    // 3. Training over every shard so far.
    if (!fs::exists(rec.checkpoint)) {
      TrainOptions t;
      for (const RoundRecord& done : result.rounds) t.data.insert(t.data.end(), done.shards.begin(), done.shards.end());
      t.data.insert(t.data.end(), rec.shards.begin(), rec.shards.end());
      t.model = o.model;
      t.config = o.train;
      t.seed = o.seed;
      t.threads = o.threads;
      t.progress = o.progress;
      const std::string partial = (run_dir / ("round-" + std::to_string(r) + ".partial.h5")).string();
      t.out = partial;
      const std::string start_from = previous.empty() ? o.warm_start : previous;  // round 1: --warm-start's
      t.warm_start = start_from;
      if (previous.empty()) t.encoder_from = o.encoder_from;
      if (fs::exists(partial)) {  // a killed attempt: continue its epochs exactly
        t.resume = partial;
        t.warm_start.clear();
      }
      TrainResult tr;
      try {
        say(o.progress, head + ": training " + std::to_string(o.train.epochs) + " epochs over " +
                            std::to_string(t.data.size()) + " shards" + (t.resume.empty() ? "" : " (resuming)"));
        tr = train(t);
      } catch (const CheckpointError& e) {
        if (t.resume.empty()) throw;
        say(o.progress, head + ": cannot resume the round's training (" + e.what() + "); starting it again");
        t.resume.clear();
        t.warm_start = start_from;
        mpi::barrier();  // every rank has read the partial checkpoint before rank 0 removes it
        if (job.rank == 0) fs::remove(partial);
        tr = train(t);
      }
      if (!tr.epochs.empty()) {
        rec.train_loss = tr.epochs.back().train_loss;
        rec.val_accuracy = tr.epochs.back().val_accuracy;
        rec.samples_per_second = tr.epochs.back().samples_per_second;
      }
      if (job.rank == 0) move_into_place(partial, rec.checkpoint);  // the trainer fsynced it
      mpi::barrier();
    } else {
      const Checkpoint header = load_checkpoint_header(rec.checkpoint);
      const json state = json::parse(header.trainer_state_json, nullptr, false);
      if (state.is_object() && state.contains("history") && !state["history"].empty()) {
        const json& last = state["history"].back();
        auto number = [&](const char* k) { return last.contains(k) && last[k].is_number() ? last[k].get<double>() : std::nan(""); };
        rec.train_loss = number("train_loss");
        rec.val_accuracy = number("val_accuracy");
        rec.samples_per_second = number("samples_per_second");
      }
    }

    // 4. Evaluation (by rank 0; the others go on to the next round's barrier).
    if (job.rank != 0) {
      result.rounds.push_back(rec);
      continue;
    }
    if (evaluate) {
      rec.eval = evaluate(rec.checkpoint, r);
      if (rec.eval.is_object() && rec.eval.contains("accuracy"))
        say(o.progress, head + ": MT accuracy " + fixed(rec.eval["accuracy"].get<double>(), 3) +
                            (rec.eval.contains("ci_low") ? " [" + fixed(rec.eval["ci_low"].get<double>(), 3) + ", " +
                                                               fixed(rec.eval["ci_high"].get<double>(), 3) + "]"
                                                         : std::string()));
    }
    rec.seconds = since(start);

    // 5. The round is durable.
    result.rounds.push_back(rec);
    if (r == o.rounds) copy_file_atomically(rec.checkpoint, final_path);
    write_state(o, result.rounds, r == o.rounds);
    say(o.progress, head + ": done in " + fixed(rec.seconds, 1) + " s");
  }
  mpi::barrier();  // rank 0 has written the last round's state
  if (job.rank == 0 && o.rounds == result.resumed_from && !fs::exists(final_path)) {  // killed between state and copy
    copy_file_atomically(result.rounds.back().checkpoint, final_path);
    write_state(o, result.rounds, true);
  }
  result.final_checkpoint = final_path;
  return result;
}

}  // namespace raygate::train
