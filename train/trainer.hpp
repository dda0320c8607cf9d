#pragma once
// The offline trainer: shards -> shuffled minibatches -> model -> loss -> RMSProp, with a
// validation pass and a checkpoint at the end of every epoch. A library call, so that
// `raygate train` and the DAgger loop (every round, over all shards so far, optionally
// warm-started from the previous round) share it. Same options and thread count -> the
// same bytes; --resume continues to exactly the weights an uninterrupted run reaches.
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "train/loss.hpp"
#include "train/model.hpp"
#include "train/relabel.hpp"

namespace raygate::train {

struct TrainOptions {
  std::vector<std::string> data;  // dataset folders (or shard files); every shard is read
  ModelKind model = ModelKind::gated_attention;
  int epochs = 10;           // total epochs (a resumed run counts those already done)
  int batch = 32;            // a batch larger than the training set takes all of it
  double lr = 1e-4;          // RMSProp learning rate (docs/training.md: why not larger)
  // When > 0: the learning rate falls linearly, epoch by epoch, from lr in the first epoch to
  // lr_end in the last of `epochs` (so a resume must keep --epochs to continue the same run).
  double lr_end = 0;
  double alpha = 0.99;       // RMSProp smoothing
  double eps = 1e-8;         // RMSProp epsilon, outside the square root (PyTorch)
  double momentum = 0;
  bool centered = false;
  double val_fraction = 0.1;  // episodes held out for validation, chosen from the seed
  uint64_t seed = 1;         // initial weights, validation split, shuffles
  int threads = 0;           // 0: every core
  LossKind loss = LossKind::huber;
  // Show each training sample mirrored left-right (turn labels swapped) with probability
  // 1/2 per epoch: the world and the direct oracle are mirror-symmetric, so this doubles
  // the distinct states seen. Validation is never mirrored.
  bool mirror = false;
  // The share of training samples shown, per epoch, with another of the training
  // instructions that pick out one object of their scene and the oracle's action towards
  // that object, drawn at random (train/relabel.hpp); 0: none. Validation keeps the
  // recorded instruction and label.
  double relabel = 0;
  // Instructions shown per training frame: the one above (recorded or relabelled), and up to
  // frame_instructions - 1 more of the frame's relabelled choices, drawn at random each epoch
  // (train/relabel.hpp, extra_choices). The convolutions run once per frame, so a frame
  // teaches several instructions for little more than the cost of one; the loss is the mean
  // over all of a batch's (frame, instruction) samples. 1: one sample per frame.
  int frame_instructions = 1;
  // How the relabelled and extra choices are drawn: uniformly among the instructions, or an
  // object of the scene first (train/relabel.hpp, RelabelDraw).
  RelabelDraw relabel_draw = RelabelDraw::instruction;
  // The network also reads the previous action (ModelConfig::previous_action).
  bool previous_action = false;
  // Leave out the states that repeat an earlier one of their episode as a training sample
  // (train/repeats.hpp: a looping learner's DAgger rows), in training and validation.
  bool drop_repeats = false;
  std::string out;           // checkpoint written at the end of every epoch (required)
  std::string resume;        // continue this checkpoint: weights, optimiser, epoch, history
  std::string warm_start;    // start from this checkpoint's weights (and optimiser state),
                             // as a new run of `epochs` epochs (DAgger rounds)
  bool progress = true;      // progress lines on stderr
  bool prefetch = true;      // read the next batch while computing this one
  // Called after each training batch's backward, before the loss check and the update
  // (1-based epoch, 0-based batch). Tests use it to inject faults (e.g. a NaN weight); not
  // part of the recorded config.
  std::function<void(int epoch, size_t batch, double loss, Model& model)> on_batch;

  // Throws std::invalid_argument naming the first bad option.
  void validate() const;
  std::string to_json() const;
  // Fills the options that the checkpoint's train_config records (for --resume).
  static TrainOptions from_json(const std::string& json);
};

struct EpochReport {
  int epoch = 0;                // 1-based
  double train_loss = 0;        // mean over the epoch's samples
  double val_loss = 0;          // NaN when there is no validation set
  double val_accuracy = 0;      // share of validation states whose argmax is the oracle's action
  double seconds = 0;
  double samples_per_second = 0;  // training states (frames) per second: forward + backward + step
};

struct TrainResult {
  std::vector<EpochReport> epochs;  // every epoch so far, resumed ones included
  size_t train_states = 0, validation_states = 0;
  size_t train_episodes = 0, validation_episodes = 0;
  size_t repeats_dropped = 0;  // with drop_repeats: states left out of both sides
  int epochs_done = 0;
  std::string checkpoint;  // options.out
};

// The learning rate of 0-based `epoch`: lr, or the linear schedule towards lr_end.
double epoch_lr(const TrainOptions& options, int epoch);

// A non-finite loss: the run stops and options.out keeps the last good checkpoint.
class TrainingDiverged : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Runs the training; writes options.out after initialisation (epoch 0) and after every
// epoch. Throws TrainingDiverged, CheckpointError, DatasetError or std::invalid_argument
// with one clear line.
TrainResult train(const TrainOptions& options);

}  // namespace raygate::train
