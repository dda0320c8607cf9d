#pragma once
// Checkpoints: one HDF5 file holding a model's tensors named and shaped as PyTorch's
// state_dict of the equivalent module (conv1.weight [128,3,8,8], gru.weight_ih_l0 [768,32],
// fc.weight [512, 8704|8960], ...), the optimiser's state under /optimizer/<state>/<name>,
// and root attributes (model kind, vocabulary, image size, epoch, configs, format version).
// Schema: docs/checkpoint.md. This layer knows nothing of the networks: it stores named
// float32 tensors; train/model_state.hpp maps a model onto them.
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace raygate::train {

inline constexpr int kCheckpointFormatVersion = 1;

// One clear, one-line error about a checkpoint file (names the file and the problem).
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct NamedTensor {
  std::string name;              // state_dict key, e.g. "conv1.weight"
  std::vector<uint64_t> shape;   // PyTorch's shape, e.g. {128, 3, 8, 8}
  std::vector<float> values;     // row-major (C order), product(shape) values

  size_t size() const;
};

struct Checkpoint {
  int format_version = kCheckpointFormatVersion;
  std::string model_kind;                // "ga" | "concat"
  std::vector<std::string> vocabulary;   // index = token id
  int height = 0, width = 0;             // image size the model was built for
  int epoch = 0;                         // epochs completed
  std::string model_config_json = "{}";  // the model's own construction parameters
  std::string train_config_json = "{}";  // the training options that produced it
  // What exact resume needs besides the tensors: seed, shuffle stream, history (JSON).
  std::string trainer_state_json = "{}";
  std::string tool_version;

  std::vector<NamedTensor> parameters;  // state_dict order
  // Optimiser state by kind ("square_avg", "momentum_buffer", "grad_avg"), each with the
  // parameters' names and shapes; scalar optimiser facts (step, lr, alpha, ...) as JSON.
  std::map<std::string, std::vector<NamedTensor>> optimizer;
  std::string optimizer_json = "{}";

  const NamedTensor* find(const std::string& name) const;
};

// Writes atomically: a temporary sibling, fsync, rename over `path`, fsync of the folder.
// On failure the temporary is removed and an existing file at `path` is left untouched.
void save_checkpoint(const std::string& path, const Checkpoint& ckpt);

// Reads every tensor and attribute and checks each tensor's checksum; throws
// CheckpointError naming the file for a missing file, a non-HDF5 or corrupt file, a format
// version from the future, or a missing piece.
Checkpoint load_checkpoint(const std::string& path);

// Reads only the root attributes (no tensors): cheap, for `raygate info`-like checks.
Checkpoint load_checkpoint_header(const std::string& path);

// Throws CheckpointError ("<path>: checkpoint is a concat model, expected ga",
// "<path>: checkpoint image size 84x150, data is 168x300") when they differ.
void require_model_kind(const std::string& path, const Checkpoint& ckpt, const std::string& kind);
void require_image_size(const std::string& path, const Checkpoint& ckpt, int height, int width);

}  // namespace raygate::train
