#pragma once
// An episode: the map generated from a seed for a mode (docs/world.md) and the instruction.
// Exactly one object of the scene fits the instruction; no object appears twice.
#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "generator/catalog.hpp"
#include "generator/config.hpp"

namespace raygate {

enum class Mode { Easy, Medium, Hard };
const char* to_string(Mode m);
Mode parse_mode(const std::string& s);  // "easy" | "medium" | "hard"; throws otherwise

inline constexpr int kObjectsPerEpisode = 5;

struct Pose {
  double x = 0, y = 0;
  double heading = 0;  // radians, 0 = facing +x, counter-clockwise positive, in (-pi, pi]
};

struct Placement {
  int object_id = 0;  // index into Catalog::objects()
  double x = 0, y = 0;
};

struct Episode {
  uint64_t seed = 0;
  Mode mode = Mode::Easy;
  Split split = Split::Train;
  int instruction_id = 0;
  int target_slot = 0;  // index into objects of the one object that fits
  std::array<Placement, kObjectsPerEpisode> objects{};
  Pose start;

  const Placement& target() const { return objects[target_slot]; }
};

// The episode for this seed; `instruction_id`, when given, fixes the instruction (it must
// be of `split`). Deterministic: the same arguments give the same episode.
Episode make_episode(const EnvConfig& config, Mode mode, Split split, uint64_t seed,
                     std::optional<int> instruction_id = std::nullopt,
                     const Catalog& catalog = Catalog::standard());

// Objects that can be the correct one for the instruction (some valid scene holds them).
std::vector<int> possible_targets(const Instruction& instruction, const Catalog& catalog);

// True when the object's whole sprite width lies inside the horizontal field of view.
bool in_field_of_view(const EnvConfig& config, const Pose& pose, const Placement& p,
                      const Catalog& catalog = Catalog::standard());

}  // namespace raygate
