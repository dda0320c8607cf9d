#pragma once
// What a shard holds, as plain records. The dataset library knows nothing of the world:
// the generator fills these in. Schema: docs/dataset.md.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace raygate::dataset {

inline constexpr int kSchemaVersion = 1;
inline constexpr int kObjectsPerEpisode = 5;
inline constexpr int kNumActions = 3;  // actions are 0..kNumActions-1

enum class Actor : uint8_t { Oracle = 0, Learner = 1 };

// One recorded state (one row of the per-step arrays).
struct StepRecord {
  uint8_t oracle_action = 0;  // the label: 0 turn left, 1 turn right, 2 forward
  uint8_t action = 0;         // the action taken
  uint8_t actor = 0;          // Actor: who chose `action`
  uint32_t episode = 0;       // row in the episode table of this shard
  uint16_t step = 0;          // 0 for the first state of the episode
};

struct ObjectRecord {
  int32_t object_id = 0;
  float x = 0, y = 0;
};

// One row of the episode table.
struct EpisodeRecord {
  uint64_t seed = 0;
  std::string mode;         // easy | medium | hard
  std::string split;        // train | test
  int32_t instruction_id = 0;
  std::string instruction;  // "Go to the red torch"
  std::vector<int32_t> tokens;
  int32_t target_object = 0;  // object id of the correct object
  int32_t target_slot = 0;    // its index in objects
  std::array<ObjectRecord, kObjectsPerEpisode> objects{};
  float agent_x = 0, agent_y = 0, agent_heading = 0;  // start pose (heading in radians)
  std::string outcome;  // success | wrong_object | timeout
  int32_t length = 0;   // actions taken = states recorded
  int32_t round = 0;    // DAgger round (0 for plain generation)
  float beta = 1;       // probability the oracle acted
  uint64_t first_step = 0;  // row of its first state in the per-step arrays (set by the writer)
};

// Shard-wide facts, stored as root attributes.
struct ShardMeta {
  std::string config_json;   // the full config that produced the shard
  std::string tool_version;  // raygate version
  int32_t height = 168, width = 300;
  // Token id -> word. Optional; when given it is stored and every token is checked to be
  // an index into it.
  std::vector<std::string> vocabulary;
};

}  // namespace raygate::dataset
