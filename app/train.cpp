// raygate train: the offline trainer over dataset folders (docs/training.md).
#include <cmath>
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "app/command.hpp"
#include "app/training_flags.hpp"
#include "train/checkpoint.hpp"
#include "train/trainer.hpp"

namespace raygate::app {
namespace {

struct TrainFlags {
  train::TrainOptions options;
  std::string model = "ga", loss = "huber", relabel_draw = "instruction";
  bool quiet = false, json = false, no_prefetch = false;
};

train::LossKind parse_loss(const std::string& name) {
  return train::parse_loss_kind(name == "ce" ? "cross-entropy" : name);
}

void add_train(CLI::App& root) {
  auto f = std::make_shared<TrainFlags>();
  train::TrainOptions& o = f->options;
  auto* cmd = root.add_subcommand(
      "train",
      "Train the Concat or Gated-Attention network on recorded demonstrations (every shard of the given "
      "folders), with RMSProp, a validation split by episode, and a checkpoint after every epoch");
  auto* data = cmd->add_option("--data", o.data, "Dataset folders (or shard files); every shard is read");
  cmd->add_option("--model", f->model, "Network: ga (Gated-Attention) | concat")
      ->capture_default_str()->check(CLI::IsMember({"ga", "concat"}));
  cmd->add_option("--epochs", o.epochs, "Total epochs (0 writes the freshly initialised checkpoint)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--batch", o.batch, "Minibatch size (larger than the data: all of it)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--lr", o.lr, "RMSProp learning rate")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--lr-end", o.lr_end,
                  "Learning rate in the last epoch: the rate falls linearly, epoch by epoch, from --lr (0: constant)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--alpha", o.alpha, "RMSProp smoothing constant")->capture_default_str()->check(CLI::Range(0.0, 0.999999));
  cmd->add_option("--eps", o.eps, "RMSProp epsilon (added outside the square root, as PyTorch)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--momentum", o.momentum, "RMSProp momentum")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_flag("--centered", o.centered, "Centred RMSProp");
  cmd->add_option("--val-fraction", o.val_fraction, "Share of episodes held out for validation (chosen from the seed)")
      ->capture_default_str()->check(CLI::Range(0.0, 0.999999));
  cmd->add_option("--seed", o.seed, "Seed for the initial weights, the validation split and the shuffles")
      ->capture_default_str();
  cmd->add_option("--threads", o.threads, "Threads (0 = all cores); results are identical for a fixed count")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--loss", f->loss, "huber (the paper's: softmax vs one-hot, delta 1) | ce (cross-entropy)")
      ->capture_default_str()->check(CLI::IsMember({"huber", "ce", "cross-entropy"}));
  cmd->add_flag("--mirror", o.mirror,
                "Show each training state mirrored left-right (turn labels swapped) with probability 1/2 per epoch; "
                "valid for the direct oracle, whose labels are mirror-symmetric");
  cmd->add_option("--frame-instructions", o.frame_instructions, kFrameInstructionsHelp)
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--relabel", o.relabel, kRelabelHelp)
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--relabel-draw", f->relabel_draw, kRelabelDrawHelp)
      ->capture_default_str()->check(CLI::IsMember({"instruction", "object"}));
  cmd->add_flag("--drop-repeats", o.drop_repeats,
                "Leave out states that repeat an earlier state of their episode (same frame and label): the "
                "rows a looping learner records in a DAgger round");
  cmd->add_flag("--previous-action", o.previous_action,
                "Also feed the network the action that led to each state (a one-hot into fc; not the paper's "
                "network): enough memory to tell a state it came back to from the first visit");
  auto* out = cmd->add_option("--out", o.out, "Checkpoint to write (after initialisation and every epoch)");
  cmd->add_option("--resume", o.resume,
                  "Continue this checkpoint where it stopped: flags not given are taken from it; the result "
                  "equals an uninterrupted run at the same thread count");
  cmd->add_option("--warm-start", o.warm_start,
                  "Start from this checkpoint's weights and optimiser state as a new run (e.g. a DAgger round)");
  cmd->add_flag("--no-prefetch", f->no_prefetch, "Read batches on the training thread (no reader thread)");
  cmd->add_flag("--quiet", f->quiet, "No progress on stderr");
  cmd->add_flag("--json", f->json, "Print the result as one JSON object on stdout");
  cmd->callback([f, cmd, data, out] {
    train::TrainOptions& o = f->options;
    o.model = train::parse_model_kind(f->model);
    o.loss = parse_loss(f->loss);
    o.relabel_draw = train::parse_relabel_draw(f->relabel_draw);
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
      if (!given("--epochs")) o.epochs = then.epochs;
      if (!given("--batch")) o.batch = then.batch;
      if (!given("--lr")) o.lr = then.lr;
      if (!given("--lr-end")) o.lr_end = then.lr_end;
      if (!given("--alpha")) o.alpha = then.alpha;
      if (!given("--eps")) o.eps = then.eps;
      if (!given("--momentum")) o.momentum = then.momentum;
      if (!given("--centered")) o.centered = then.centered;
      if (!given("--val-fraction")) o.val_fraction = then.val_fraction;
      if (!given("--seed")) o.seed = then.seed;
      if (!given("--threads")) o.threads = then.threads;
      if (!given("--loss")) o.loss = then.loss;
      if (!given("--mirror")) o.mirror = then.mirror;
      if (!given("--relabel")) o.relabel = then.relabel;
      if (!given("--frame-instructions")) o.frame_instructions = then.frame_instructions;
      if (!given("--relabel-draw")) o.relabel_draw = then.relabel_draw;
      if (!given("--previous-action")) o.previous_action = then.previous_action;
      if (!given("--drop-repeats")) o.drop_repeats = then.drop_repeats;
      if (!given("--out")) o.out = o.resume;
    } else {
      if (data->count() == 0) throw CLI::RequiredError("--data");
      if (out->count() == 0) throw CLI::RequiredError("--out");
    }
    o.progress = !f->quiet;
    o.prefetch = !f->no_prefetch;
    const train::TrainResult r = train::train(o);
    if (f->json) {
      nlohmann::json epochs = nlohmann::json::array();
      auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
      for (const auto& e : r.epochs)
        epochs.push_back({{"epoch", e.epoch}, {"train_loss", num(e.train_loss)}, {"val_loss", num(e.val_loss)},
                          {"val_accuracy", num(e.val_accuracy)}, {"seconds", e.seconds},
                          {"samples_per_second", e.samples_per_second}});
      std::printf("%s\n", nlohmann::json({{"checkpoint", r.checkpoint}, {"epochs_done", r.epochs_done},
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
