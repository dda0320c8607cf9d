#pragma once
// `raygate predict`: a checkpoint's policy on every state of a dataset, in dataset order
// (shard by shard, row by row), written to one HDF5 file: probabilities [N,3] float32,
// for GA the attention vector [N,64], and where each state came from (shard [N], row [N],
// with the shard paths as a JSON attribute). The recurrent network (ga-lstm) runs each
// episode from its first step, its memory carried through, and its attention is its
// episode's. Streams: memory is bounded by the batch.
#include <cstdint>
#include <string>
#include <vector>

namespace raygate::train {

struct PredictOptions {
  std::string checkpoint;
  std::vector<std::string> data;  // dataset folders or shard files
  std::string out;                // predictions file (written atomically)
  int batch = 64;
  int threads = 0;                // 0: every core
  bool progress = true;
};

struct PredictResult {
  size_t states = 0, shards = 0;
  std::string model_kind;
  double accuracy = 0;  // share of states whose argmax is the oracle's action
};

// Throws CheckpointError / DatasetError naming the file (wrong image size, unreadable ...).
PredictResult predict(const PredictOptions& options);

}  // namespace raygate::train
