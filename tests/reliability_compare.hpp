#pragma once
// Shared by the reliability_* suites: "the same result" made precise. Two shards hold the
// same arrays (every step, episode row and frame pixel, and the config); two checkpoints
// hold the same tensors (weights and optimiser state, bit for bit) at the same epoch. Each
// returns "" when equal, else the first difference, one line.
#include <cstring>
#include <string>
#include <vector>

#include "dataset/shard.hpp"
#include "dataset/verify.hpp"
#include "train/checkpoint.hpp"

namespace raygate::reliability {

inline std::string episode_difference(const dataset::EpisodeRecord& a, const dataset::EpisodeRecord& b) {
  auto objects_equal = [&] {
    for (int k = 0; k < dataset::kObjectsPerEpisode; ++k)
      if (a.objects[k].object_id != b.objects[k].object_id || a.objects[k].x != b.objects[k].x ||
          a.objects[k].y != b.objects[k].y)
        return false;
    return true;
  };
  if (a.seed != b.seed) return "seed";
  if (a.mode != b.mode || a.split != b.split) return "mode or split";
  if (a.instruction_id != b.instruction_id || a.instruction != b.instruction || a.tokens != b.tokens)
    return "instruction";
  if (a.target_object != b.target_object || a.target_slot != b.target_slot) return "target";
  if (!objects_equal()) return "objects";
  if (a.agent_x != b.agent_x || a.agent_y != b.agent_y || a.agent_heading != b.agent_heading) return "start pose";
  if (a.outcome != b.outcome || a.length != b.length) return "outcome or length";
  if (a.round != b.round || a.beta != b.beta || a.first_step != b.first_step) return "round, beta or first step";
  return "";
}

inline std::string shard_difference(const std::string& path_a, const std::string& path_b) {
  try {
    const dataset::ShardReader a(path_a), b(path_b);
    if (a.meta().config_json != b.meta().config_json) return "config differs";
    if (a.meta().height != b.meta().height || a.meta().width != b.meta().width) return "frame size differs";
    if (a.meta().vocabulary != b.meta().vocabulary) return "vocabulary differs";
    if (a.episodes().size() != b.episodes().size())
      return std::to_string(a.episodes().size()) + " vs " + std::to_string(b.episodes().size()) + " episodes";
    for (size_t i = 0; i < a.episodes().size(); ++i) {
      const std::string d = episode_difference(a.episodes()[i], b.episodes()[i]);
      if (!d.empty()) return "episode " + std::to_string(i) + ": " + d + " differs";
    }
    if (a.num_steps() != b.num_steps())
      return std::to_string(a.num_steps()) + " vs " + std::to_string(b.num_steps()) + " steps";
    std::vector<uint8_t> fa(a.frame_bytes()), fb(b.frame_bytes());
    for (size_t i = 0; i < a.num_steps(); ++i) {
      const auto &sa = a.steps()[i], &sb = b.steps()[i];
      if (sa.oracle_action != sb.oracle_action || sa.action != sb.action || sa.actor != sb.actor ||
          sa.episode != sb.episode || sa.step != sb.step)
        return "step " + std::to_string(i) + " differs";
      a.read_frame(i, fa.data());
      b.read_frame(i, fb.data());
      if (fa != fb) return "frame " + std::to_string(i) + " differs";
    }
    return "";
  } catch (const std::exception& e) {
    return std::string("cannot compare: ") + e.what();
  }
}

inline std::string tensors_difference(const std::vector<train::NamedTensor>& a, const std::vector<train::NamedTensor>& b,
                                      const std::string& what) {
  if (a.size() != b.size()) return what + ": " + std::to_string(a.size()) + " vs " + std::to_string(b.size()) + " tensors";
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].name != b[i].name || a[i].shape != b[i].shape) return what + ": tensor " + a[i].name + " vs " + b[i].name;
    if (a[i].values.size() != b[i].values.size() ||
        std::memcmp(a[i].values.data(), b[i].values.data(), a[i].values.size() * sizeof(float)) != 0)
      return what + ": values of " + a[i].name + " differ";
  }
  return "";
}

// Weights and optimiser state, bit for bit, and the epoch.
inline std::string checkpoint_difference(const std::string& path_a, const std::string& path_b) {
  try {
    const train::Checkpoint a = train::load_checkpoint(path_a), b = train::load_checkpoint(path_b);
    if (a.model_kind != b.model_kind) return "model " + a.model_kind + " vs " + b.model_kind;
    if (a.epoch != b.epoch) return "epoch " + std::to_string(a.epoch) + " vs " + std::to_string(b.epoch);
    std::string d = tensors_difference(a.parameters, b.parameters, "weights");
    if (!d.empty()) return d;
    if (a.optimizer.size() != b.optimizer.size()) return "optimiser state kinds differ";
    for (const auto& [kind, tensors] : a.optimizer) {
      const auto it = b.optimizer.find(kind);
      if (it == b.optimizer.end()) return "optimiser state " + kind + " missing";
      d = tensors_difference(tensors, it->second, "optimiser " + kind);
      if (!d.empty()) return d;
    }
    return "";
  } catch (const std::exception& e) {
    return std::string("cannot compare: ") + e.what();
  }
}

// "" when a file named *.h5 is whole: a shard that verifies, or a checkpoint that loads
// with every tensor's checksum right. Otherwise the problem.
inline std::string whole_file_problem(const std::string& path) {
  const dataset::VerifyReport r = dataset::verify_shard(path, {1, true});
  if (r.ok) return "";
  try {
    train::load_checkpoint(path);
    return "";
  } catch (const std::exception& e) {
    return "neither a shard that verifies (" + r.problem + ") nor a checkpoint that loads (" + e.what() + ")";
  }
}

}  // namespace raygate::reliability
