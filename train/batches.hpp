#pragma once
// Minibatches streamed from the shards of one or more dataset folders. Only the small
// per-step and per-episode tables are held in memory (tens of bytes per state); frames are
// read from HDF5 batch by batch, so peak memory is bounded by the batch size, not by the
// dataset size. A background thread reads and converts the next batch while the caller
// computes on the current one.
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <stdexcept>  // before dataset/shard.hpp, which uses std::runtime_error without it
#include <string>
#include <thread>
#include <vector>

#include "dataset/shard.hpp"
#include "generator/random.hpp"
#include "train/model.hpp"

namespace raygate::train {

class Relabels;

// One recorded state: shard number (index into TrainingData::shards()) and row in it.
struct StateRef {
  uint32_t shard = 0;
  uint32_t row = 0;
  bool operator==(const StateRef& o) const { return shard == o.shard && row == o.row; }
};

// Every shard of the given folders (or files), in folder order then name order.
class TrainingData {
 public:
  // Throws DatasetError for a folder without shards, or shards of different image sizes
  // (naming both files).
  explicit TrainingData(const std::vector<std::string>& dirs_or_files);

  const std::vector<dataset::ShardReader>& shards() const { return shards_; }
  int height() const { return height_; }
  int width() const { return width_; }
  size_t num_states() const { return num_states_; }
  size_t num_episodes() const;
  // Every state in dataset order (shard by shard, row by row).
  std::vector<StateRef> all_states() const;

  const dataset::StepRecord& step(StateRef s) const { return shards_[s.shard].steps()[s.row]; }
  const dataset::EpisodeRecord& episode(StateRef s) const;

 private:
  std::vector<dataset::ShardReader> shards_;
  int height_ = 0, width_ = 0;
  size_t num_states_ = 0;
};

// Train and validation states, split by episode: an episode's states all land on one side.
// Episodes are ranked by a hash of (seed, episode seed, shard-local tie-break) and the first
// round(fraction * episodes) go to validation, so the split depends only on the seed and
// the episodes, not on shard order, and a map seen in training is never validated on.
struct DataSplit {
  std::vector<StateRef> train, validation;
};
DataSplit split_by_episode(const TrainingData& data, double validation_fraction, uint64_t seed);

// The generator of one epoch's draws for one purpose (a tag such as "shuffle"): depends only
// on (seed, purpose, epoch), so exact resume needs no RNG state.
Random epoch_random(uint64_t seed, uint64_t purpose, int epoch);

// One epoch's order of `count` items (states, or the recurrent network's episodes): a
// Fisher-Yates shuffle seeded by (seed, epoch), so an epoch's order depends only on these
// (exact resume needs no RNG state beyond them).
std::vector<size_t> shuffled_order(size_t count, uint64_t seed, int epoch);
// `states` in shuffled_order.
std::vector<StateRef> shuffled(const std::vector<StateRef>& states, uint64_t seed, int epoch);

// Which of an epoch's `count` training samples are shown mirrored (1) or as recorded (0):
// a fair coin per position, seeded by (seed, epoch), so resume needs no state beyond them.
std::vector<uint8_t> mirror_plan(size_t count, uint64_t seed, int epoch);

// The world and the direct oracle are symmetric under a left-right mirror: the mirrored
// frame of a state is labelled with the other turn. In place on one uint8 HWC frame.
void mirror_frame(uint8_t* hwc, int height, int width);
inline int mirror_label(int action) { return action == 0 ? 1 : action == 1 ? 0 : action; }
// One minibatch, ready for the networks.
struct Batch {
  int size = 0;                            // samples
  int frames = 0;                          // frames in `images` (= size unless frames are shared)
  // The whole batch's samples and frames, over every part (BatchPlan::parts; = size and
  // frames with one part): a part's gradient is weighted by size / whole_size.
  int whole_size = 0, whole_frames = 0;
  int height = 0, width = 0;
  FrameLayout layout = FrameLayout::hwc;
  std::vector<float> images;               // pixels / 255: [frames, H, W, 3] (hwc) or [frames, 3, H, W] (chw)
  // [size]: the frame each sample shows (Network::forward's frame_of); empty when sample i
  // shows frame i.
  std::vector<int> frame_of;
  std::vector<std::vector<int>> tokens;    // [size][words]: the episode's instruction
  std::vector<int> labels;                 // [size]: the oracle's action (0 left, 1 right, 2 forward)
  std::vector<StateRef> states;            // [size]: where each sample came from
  // Whole-episode batches (BatchPlan::episode_lengths): the lengths of this part's episodes,
  // whose states are the samples one after another in step order.
  std::vector<int> lengths;
};

// uint8 HWC (one frame, height x width x 3) -> float CHW / 255 at out (PyTorch's layout).
void frame_to_chw(const uint8_t* hwc, int height, int width, float* chw);
// uint8 HWC -> float HWC / 255 (n = height * width * 3 values).
void frame_to_float(const uint8_t* hwc, size_t n, float* out);

// What a BatchStream reads, and how each state is shown.
struct BatchPlan {
  std::vector<StateRef> states;  // in the order read
  int batch_size = 32;           // frames per batch (the last may be smaller)
  bool prefetch = true;          // a background thread prepares the next batch
  FrameLayout layout = FrameLayout::hwc;
  // Empty, or one entry per state: 1 shows that state mirrored (frame flipped left-right,
  // turn labels swapped; see mirror_frame).
  std::vector<uint8_t> mirrored;
  // When given, with one choice per state (relabel_plan): state i is shown with the
  // instruction and label of its choice relabel_choice[i] (0: the recorded ones).
  const Relabels* relabels = nullptr;
  std::vector<uint32_t> relabel_choice;
  // > 0 (with relabels): each state's frame is shown with up to `extra` more choices,
  // extra_choice[i * extra + k] (kNoChoice: none), as further samples of the same frame
  // (Batch::frame_of): a batch then holds batch_size frames and up to (1 + extra) times as
  // many samples.
  int extra = 0;
  std::vector<uint32_t> extra_choice;
  // Data-parallel training: each batch of batch_size frames is cut into `parts` contiguous
  // pieces (mpi::share_of; a piece may be empty) and this stream reads piece `part` only.
  int part = 0, parts = 1;
  // Whole episodes (the recurrent network, which learns through time): when not empty,
  // `states` holds episodes one after another in step order, episode_lengths[k] states each,
  // and batch j holds episodes [batch_ends[j-1], batch_ends[j]) (from 0 for the first);
  // batch_size is then unused, and a part takes a contiguous share of each batch's episodes.
  // An episode shows one relabelled choice at every step (episode_relabel_plan) and one
  // instruction per frame (extra 0).
  std::vector<uint32_t> episode_lengths;
  std::vector<uint32_t> batch_ends;
};

// Reads `states` in the given order as batches of `batch_size` (the last may be smaller),
// frames converted to floats / 255 in `layout`. The networks take hwc directly (their
// convolutions run channels-last), which saves a transpose; chw is PyTorch's layout.
// With prefetch, a background thread prepares the next batch (ShardReader::read_frame is
// thread-safe, so other readers of the same shards may run meanwhile).
class BatchStream {
 public:
  BatchStream(const TrainingData& data, BatchPlan plan);
  ~BatchStream();
  BatchStream(const BatchStream&) = delete;
  BatchStream& operator=(const BatchStream&) = delete;

  size_t num_batches() const;
  // The next batch into `out` (its buffers are reused); false when all have been read.
  // Rethrows a reading error from the background thread.
  bool next(Batch& out);

 private:
  void fill(size_t batch_index, Batch& b) const;
  void produce();

  const TrainingData& data_;
  std::vector<StateRef> states_;
  std::vector<uint8_t> mirrored_;  // empty, or one flag per state
  const Relabels* relabels_;       // null, or the choices shown by relabel_choice_
  std::vector<uint32_t> relabel_choice_;
  int extra_;                              // more choices per frame (0: one sample per frame)
  std::vector<uint32_t> extra_choice_;     // [states * extra_]
  int batch_size_;
  int part_, parts_;
  std::vector<uint32_t> episode_lengths_, batch_ends_;  // whole-episode batches (or empty)
  std::vector<size_t> episode_first_;                   // [episodes + 1]: each one's first state
  FrameLayout layout_;
  size_t next_index_ = 0;  // next batch handed out
  // Prefetch, one batch ahead: the worker fills its own batch, then swaps it with slot_ once
  // the consumer has taken the previous one; buffers cycle among three Batch objects.
  bool prefetch_;
  std::thread worker_;
  std::mutex mutex_;
  std::condition_variable cv_;
  Batch slot_;
  bool slot_full_ = false;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace raygate::train
