// raygate train: the offline trainer over dataset folders (docs/training.md).
#include <cmath>
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "app/command.hpp"
#include "app/training_flags.hpp"
#include "base/mpi_job.hpp"
#include "train/checkpoint.hpp"
#include "train/trainer.hpp"

namespace raygate::app {
namespace {

struct TrainFlags {
  train::TrainOptions options;
  std::string model = "ga";
  bool quiet = false, json = false, no_prefetch = false;
};

void add_train(CLI::App& root) {
  auto f = std::make_shared<TrainFlags>();
  train::TrainOptions& o = f->options;
  auto* cmd = root.add_subcommand(
      "train",
      "Train the Concat, Gated-Attention or recurrent Gated-Attention network on recorded demonstrations (every shard of the given "
      "folders), with RMSProp, a validation split by episode, and a checkpoint after every epoch. Without "
      "tuning flags it trains with the best measured settings (shown as defaults); --recipe paper for the paper's");
  auto* data = cmd->add_option("--data", o.data, "Dataset folders (or shard files); every shard is read");
  cmd->add_option("--model", f->model,
                  "Network: ga (Gated-Attention) | concat | ga-lstm (the recurrent Gated-Attention network, trained "
                  "on whole episodes: --batch counts states, whole episodes until it is reached)")
      ->capture_default_str()->check(CLI::IsMember({"ga", "concat", "ga-lstm"}));
  const auto settings =
      add_training_flags(*cmd, "Total epochs, a resumed run counting those done (0 writes the freshly initialised checkpoint)");
  cmd->add_option("--seed", o.seed, "Seed for the initial weights, the validation split and the shuffles")
      ->capture_default_str();
  cmd->add_option("--threads", o.threads, "Threads (0 = all cores; under mpirun, each rank its share of its machine's); results are identical for a fixed count")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  auto* out = cmd->add_option("--out", o.out, "Checkpoint to write (after initialisation and every epoch)");
  cmd->add_option("--resume", o.resume,
                  "Continue this checkpoint where it stopped: flags not given are taken from it; the result "
                  "equals an uninterrupted run at the same thread count");
  cmd->add_option("--warm-start", o.warm_start,
                  "Start from this checkpoint's weights and optimiser state as a new run (e.g. a DAgger round)");
  cmd->add_option("--encoder-from", o.encoder_from,
                  "--model ga-lstm: start from this ga checkpoint's encoder (conv1-3, embedding, gru, attention), the "
                  "rest drawn from --seed; where ga-lstm alone stays at the action prior (docs/training.md)");
  cmd->add_flag("--no-prefetch", f->no_prefetch, "Read batches on the training thread (no reader thread)");
  cmd->add_flag("--quiet", f->quiet, "No progress on stderr");
  cmd->add_flag("--json", f->json, "Print the result as one JSON object on stdout");
  cmd->callback([f, cmd, data, out, settings] {
    train::TrainOptions& o = f->options;
    o.model = train::parse_model_kind(f->model);
    if (!o.resume.empty()) {
      // Flags not given continue the checkpoint's run.
      const train::Checkpoint header = train::load_checkpoint_header(o.resume);
      train::TrainOptions then;
      try {  // the stored options are input too: a bad one is named with its file
        then = train::TrainOptions::from_json(header.train_config_json);
      } catch (const std::exception& e) {
        throw train::CheckpointError(o.resume + ": " + e.what());
      }
      auto given = [&](const char* flag) { return cmd->count(flag) > 0; };
      if (!given("--data")) o.data = then.data;
      if (!given("--model")) o.model = then.model;
      if (!given("--seed")) o.seed = then.seed;
      if (!given("--threads")) o.threads = then.threads;
      if (!given("--out")) o.out = o.resume;
      o.config = training_config(*cmd, *settings, given("--recipe") ? recipe_settings(*settings, o.model) : then.config);
    } else {
      if (data->count() == 0) throw CLI::RequiredError("--data");
      if (out->count() == 0) throw CLI::RequiredError("--out");
      o.config = training_config(*cmd, *settings, o.model);
    }
    o.progress = !f->quiet;
    o.prefetch = !f->no_prefetch;
    const train::TrainResult r = naming_flags([&] { return train::train(o); });
    if (mpi::job().rank != 0) return;  // the ranks trained one network: rank 0 reports it
    if (f->json) {
      nlohmann::json epochs = nlohmann::json::array();
      auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
      for (const auto& e : r.epochs)
        epochs.push_back({{"epoch", e.epoch}, {"train_loss", num(e.train_loss)}, {"val_loss", num(e.val_loss)},
                          {"val_accuracy", num(e.val_accuracy)}, {"seconds", e.seconds},
                          {"samples_per_second", e.samples_per_second}, {"allreduce_seconds", e.allreduce_seconds},
                          {"wait_seconds", e.wait_seconds}});
      std::printf("%s\n", nlohmann::json({{"checkpoint", r.checkpoint}, {"epochs_done", r.epochs_done}, {"ranks", r.ranks},
                                          {"train_states", r.train_states}, {"validation_states", r.validation_states},
                                          {"repeats_dropped", r.repeats_dropped},
                                          {"train_episodes", r.train_episodes},
                                          {"validation_episodes", r.validation_episodes}, {"epochs", epochs}})
                              .dump()
                              .c_str());
    } else {
      std::printf("wrote %s: %d epochs", r.checkpoint.c_str(), r.epochs_done);
      if (!r.epochs.empty() && std::isfinite(r.epochs.back().val_accuracy))
        std::printf(", validation action accuracy %.4f", r.epochs.back().val_accuracy);
      std::printf("\n");
    }
  });
}

}  // namespace

RAYGATE_COMMAND("train", add_train);

}  // namespace raygate::app
