#pragma once
// The offline trainer: shards -> shuffled minibatches (whole episodes for the recurrent
// network) -> model -> loss -> RMSProp, with a validation pass and a checkpoint at the end
// of every epoch. A library call, so that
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
#include "train/train_config.hpp"

namespace raygate::train {

struct TrainOptions {
  std::vector<std::string> data;  // dataset folders (or shard files); every shard is read
  ModelKind model = ModelKind::gated_attention;
  TrainConfig config;        // the training settings (train/train_config.hpp)
  uint64_t seed = 1;         // initial weights, validation split, shuffles
  int threads = 0;           // 0: every core
  std::string out;           // checkpoint written at the end of every epoch (required)
  std::string resume;        // continue this checkpoint: weights, optimiser, epoch, history
  std::string warm_start;    // start from this checkpoint's weights (and optimiser state),
                             // as a new run of config.epochs epochs (DAgger rounds)
  std::string encoder_from;  // ga-lstm: a ga checkpoint whose encoder (conv1-3, embedding, gru,
                             // attention) the new network starts from; the rest from the seed
  bool progress = true;      // progress lines on stderr
  bool prefetch = true;      // read the next batch while computing this one
  // Called after each training batch's backward, before the loss check and the update
  // (1-based epoch, 0-based batch), for the feed-forward networks. Tests use it to inject
  // faults (e.g. a NaN weight); not part of the recorded config.
  std::function<void(int epoch, size_t batch, double loss, Model& model)> on_batch;

  // Throws std::invalid_argument (SettingError for a setting) naming the first bad option.
  void validate() const;
  // The checkpoint's train_config: {"schema", "data", "model", "seed", "threads", "warm_start",
  // "settings"}, and "encoder_from" when given.
  std::string to_json() const;
  // Reads a train_config of any schema (version 1 through migrate_v1_settings).
  static TrainOptions from_json(const std::string& json);
};

struct EpochReport {
  int epoch = 0;                // 1-based
  double train_loss = 0;        // mean over the epoch's samples
  double val_loss = 0;          // NaN when there is no validation set
  double val_accuracy = 0;      // share of validation states whose argmax is the oracle's action
  double seconds = 0;
  double samples_per_second = 0;  // training states (frames) per second: forward + backward + step
  double allreduce_seconds = 0;   // under MPI: summing the ranks' gradients and counters
  double wait_seconds = 0;        // under MPI: waiting for the slowest rank before each sum
};

struct TrainResult {
  std::vector<EpochReport> epochs;  // every epoch so far, resumed ones included
  size_t train_states = 0, validation_states = 0;
  size_t train_episodes = 0, validation_episodes = 0;
  size_t repeats_dropped = 0;  // with drop_repeats: states left out of both sides
  int epochs_done = 0;
  int ranks = 1;           // MPI ranks that trained it (data-parallel)
  std::string checkpoint;  // options.out
};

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
