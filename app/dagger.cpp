// raygate dagger: the BC/DAgger loop (train/dagger.hpp) with MT accuracy after every round.
#include <cmath>
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "app/command.hpp"
#include "app/env_flags.hpp"
#include "app/training_flags.hpp"
#include "base/mpi_job.hpp"
#include "eval/checkpoint_accuracy.hpp"
#include "train/dagger.hpp"

namespace raygate::app {
namespace {

struct DaggerFlags {
  train::DaggerOptions options;
  std::string algo = "dagger", model = "ga", mode = "easy";
  long long seed = 1;
  int eval_episodes = 100;
  bool quiet = false, json = false;
  EnvFlags env;
};

void add_dagger(CLI::App& root) {
  auto f = std::make_shared<DaggerFlags>();
  train::DaggerOptions& o = f->options;
  auto* cmd = root.add_subcommand(
      "dagger",
      "Imitation learning in rounds: each round records --episodes-per-round episodes into a new shard (BC: the "
      "oracle acts; DAgger: the oracle acts with probability beta, falling linearly from 1 in round 1 to 0 in the "
      "last, the previous round's network otherwise; the oracle labels every state), trains --epochs epochs over "
      "all shards so far (warm-started), writes RUN_DIR/round-<r>.h5 and evaluates MT accuracy (RUN_DIR/curve.json). "
      "The defaults are the small preset's easy cell (best measured settings); --recipe paper for the paper's. "
      "A killed run resumes from its last finished round when rerun with the same flags");
  cmd->add_option("--algo", f->algo, "bc | dagger")->capture_default_str()->check(CLI::IsMember({"bc", "dagger"}));
  cmd->add_option("--model", f->model, "ga (Gated-Attention) | concat | ga-lstm (recurrent, trained on whole episodes)")
      ->capture_default_str()->check(CLI::IsMember({"ga", "concat", "ga-lstm"}));
  cmd->add_option("--mode", f->mode, "easy | medium | hard")
      ->capture_default_str()->check(CLI::IsMember({"easy", "medium", "hard"}));
  cmd->add_option("--rounds", o.rounds, "Outer iterations R")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--episodes-per-round", o.episodes_per_round, "Episodes K recorded per round")
      ->capture_default_str()->check(CLI::PositiveNumber);
  const auto settings = add_training_flags(*cmd, "Epochs E per round over all shards so far");
  cmd->add_option("--seed", f->seed, "Run seed in [0, 2^32): maps (a distinct run seed per round), weights, shuffles, "
                                     "evaluation maps")
      ->capture_default_str();
  cmd->add_option("--threads", o.threads, "Threads (0 = all cores); results are identical for a fixed count")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--oracle", o.oracle,
                  "Oracle variant that labels (and acts with probability beta): direct | scan (scan needs --no-mirror)")
      ->capture_default_str()->check(CLI::IsMember({"direct", "scan"}));
  cmd->add_option("--eval-episodes", f->eval_episodes, "MT evaluation episodes after each round (0: none)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--out", o.out_dir, "Run folder RUN_DIR")->required();
  cmd->add_option("--first-round-from", o.first_round_from,
                  "A BC run folder with the same flags but --algo bc: DAgger's round 1 (beta 1) is BC's bit for bit, "
                  "so it is copied from there instead of recomputed (when that run has finished round 1 at the same "
                  "thread count; otherwise this run says why and computes its own)");
  cmd->add_option("--encoder-from", o.encoder_from,
                  "--model ga-lstm: round 1 starts from this ga checkpoint's encoder (conv1-3, embedding, gru, "
                  "attention); later rounds continue from the previous round as always");
  cmd->add_option("--warm-start", o.warm_start,
                  "Round 1 starts from this checkpoint's weights (the same --model), as each later round starts from "
                  "the round before: e.g. an easy run's final.h5 for a medium run");
  cmd->add_flag("--quiet", f->quiet, "No progress on stderr");
  cmd->add_flag("--json", f->json, "Print the rounds as one JSON object on stdout");
  add_env_flags(*cmd, f->env);
  cmd->callback([f, cmd, settings] {
    train::DaggerOptions& o = f->options;
    o.algo = train::parse_imitation_algo(f->algo);
    o.model = train::parse_model_kind(f->model);
    o.mode = parse_mode(f->mode);
    o.train = training_config(*cmd, *settings, o.model);
    o.seed = run_seed(f->seed);
    o.env = env_config(f->env);
    o.progress = !f->quiet;
    train::RoundEvaluator evaluate;
    if (f->eval_episodes > 0)
      evaluate = [f](const std::string& checkpoint, int) {
        eval::CheckpointEval e;
        e.env = f->options.env;
        e.mode = f->options.mode;
        e.split = Split::Train;
        e.episodes = static_cast<uint64_t>(f->eval_episodes);
        e.seed = f->options.seed;
        e.threads = f->options.threads;
        return eval::evaluate_checkpoint(checkpoint, e).to_json();
      };
    const train::DaggerResult r = naming_flags([&] { return train::run_dagger(o, evaluate); });
    if (mpi::job().rank != 0) return;  // rank 0 evaluated and recorded the rounds
    if (f->json) {
      nlohmann::json rounds = nlohmann::json::array();
      for (const auto& rec : r.rounds) rounds.push_back(train::to_json(rec));
      std::printf("%s\n", nlohmann::json({{"final", r.final_checkpoint}, {"rounds", rounds}}).dump().c_str());
      return;
    }
    std::printf("round  beta   states  oracle/learner steps  MT accuracy\n");
    for (const auto& rec : r.rounds) {
      std::printf("%5d  %.3f  %6llu  %8llu/%-8llu  ", rec.round, rec.beta, static_cast<unsigned long long>(rec.states),
                  static_cast<unsigned long long>(rec.oracle_steps), static_cast<unsigned long long>(rec.learner_steps));
      if (rec.eval.is_object() && rec.eval.contains("accuracy"))
        std::printf("%.3f [%.3f, %.3f]\n", rec.eval["accuracy"].get<double>(), rec.eval.value("ci_low", 0.0),
                    rec.eval.value("ci_high", 0.0));
      else
        std::printf("-\n");
    }
    std::printf("final checkpoint: %s\n", r.final_checkpoint.c_str());
  });
}

}  // namespace

RAYGATE_COMMAND("dagger", add_dagger);

}  // namespace raygate::app
