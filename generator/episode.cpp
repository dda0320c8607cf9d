#include "generator/episode.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "base/error_text.hpp"
#include "generator/random.hpp"

namespace raygate {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kOriginalRoom = 384;  // docs/world.md's mode coordinates are for this room size

// Objects that may stand beside `target` without fitting the instruction or spoiling the
// target's fit (for a superlative, a same-attribute object must be smaller/larger by more
// than the threshold).
std::vector<int> distractor_pool(const Description& d, const ObjectKind& target, const Catalog& catalog) {
  std::vector<int> pool;
  for (const auto& o : catalog.objects()) {
    if (o.id == target.id) continue;
    if (!has_attributes(d, o)) {
      pool.push_back(o.id);
    } else if (d.superlative != Superlative::None) {
      double margin = d.superlative == Superlative::Largest ? target.size - o.size : o.size - target.size;
      if (margin > kSizeThreshold) pool.push_back(o.id);
    }
  }
  return pool;
}

template <class T>
void shuffle(std::vector<T>& v, Random& rng) {
  for (size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[rng.below(i)]);
}

void place_easy_or_medium(const EnvConfig& config, Mode mode, const Catalog& catalog, Random& rng, Episode& e) {
  const double s = config.room_size / kOriginalRoom;
  e.start = {128 * s, 192 * s, 0.0};
  for (int i = 0; i < kObjectsPerEpisode; ++i) {
    Placement& p = e.objects[i];
    p.y = (192 + 64 * (i - 2)) * s;
    if (mode == Mode::Easy) {
      p.x = 256 * s;
      continue;
    }
    // Uniform in [192, 352) conditioned on the whole object being in view.
    for (int tries = 0;; ++tries) {
      if (tries == 10000)
        throw std::runtime_error("medium mode: no in-view position for an object; widen fov_degrees");
      p.x = rng.uniform(192, 352) * s;
      if (in_field_of_view(config, e.start, p, catalog)) break;
    }
  }
}

void place_hard(const EnvConfig& config, Random& rng, Episode& e) {
  // Dart throwing: 6 points at least 90 apart inside the room less a 32-unit margin.
  const double s = config.room_size / kOriginalRoom;
  const double lo = 32 * s, hi = config.room_size - 32 * s, min_dist = 90 * s;
  std::array<std::pair<double, double>, kObjectsPerEpisode + 1> pts;
  for (int restart = 0;; ++restart) {
    if (restart == 1000) throw std::runtime_error("hard mode: Poisson-disc sampling failed");
    int n = 0;
    for (int tries = 0; n < static_cast<int>(pts.size()) && tries < 10000; ++tries) {
      double x = rng.uniform(lo, hi), y = rng.uniform(lo, hi);
      bool ok = true;
      for (int j = 0; j < n && ok; ++j) ok = std::hypot(x - pts[j].first, y - pts[j].second) >= min_dist;
      if (ok) pts[n++] = {x, y};
    }
    if (n == static_cast<int>(pts.size())) break;
  }
  const int quarter = static_cast<int>(rng.below(4));
  double heading = quarter * kPi / 2;
  if (heading > kPi) heading -= 2 * kPi;
  e.start = {pts[0].first, pts[0].second, heading};
  for (int i = 0; i < kObjectsPerEpisode; ++i) {
    e.objects[i].x = pts[i + 1].first;
    e.objects[i].y = pts[i + 1].second;
  }
}

}  // namespace

const char* to_string(Mode m) {
  switch (m) {
    case Mode::Easy: return "easy";
    case Mode::Medium: return "medium";
    case Mode::Hard: return "hard";
  }
  return "?";
}

Mode parse_mode(const std::string& s) {
  if (s == "easy") return Mode::Easy;
  if (s == "medium") return Mode::Medium;
  if (s == "hard") return Mode::Hard;
  throw std::runtime_error("unknown mode " + quoted(s) + " (expected easy, medium or hard)");
}

std::vector<int> possible_targets(const Instruction& instruction, const Catalog& catalog) {
  std::vector<int> targets;
  for (const auto& o : catalog.objects())
    if (has_attributes(instruction.description, o) &&
        distractor_pool(instruction.description, o, catalog).size() >= kObjectsPerEpisode - 1)
      targets.push_back(o.id);
  return targets;
}

bool in_field_of_view(const EnvConfig& config, const Pose& pose, const Placement& p, const Catalog& catalog) {
  const double dx = p.x - pose.x, dy = p.y - pose.y;
  const double dist = std::hypot(dx, dy);
  double angle = std::atan2(dy, dx) - pose.heading;
  angle = std::remainder(angle, 2 * kPi);
  const double half_width = catalog.object(p.object_id).width / 2;
  const double extent = dist > half_width ? std::asin(half_width / dist) : kPi / 2;
  return std::abs(angle) + extent <= config.fov_degrees * kPi / 360;
}

Episode make_episode(const EnvConfig& config, Mode mode, Split split, uint64_t seed,
                     std::optional<int> instruction_id, const Catalog& catalog) {
  Random rng(seed);
  Episode e;
  e.seed = seed;
  e.mode = mode;
  e.split = split;
  if (instruction_id) {
    if (catalog.instruction(*instruction_id).split != split)
      throw std::invalid_argument("instruction '" + catalog.instruction(*instruction_id).text +
                                  "' is not of the " + to_string(split) + " split");
    e.instruction_id = *instruction_id;
  } else {
    const auto ids = catalog.instructions_of(split);
    e.instruction_id = ids[rng.below(ids.size())];
  }
  const Instruction& in = catalog.instruction(e.instruction_id);
  const auto targets = possible_targets(in, catalog);
  if (targets.empty()) throw std::runtime_error("instruction '" + in.text + "' can describe no object");
  const ObjectKind& target = catalog.object(targets[rng.below(targets.size())]);
  auto pool = distractor_pool(in.description, target, catalog);
  shuffle(pool, rng);
  std::vector<int> scene{target.id};
  scene.insert(scene.end(), pool.begin(), pool.begin() + (kObjectsPerEpisode - 1));
  shuffle(scene, rng);
  for (int i = 0; i < kObjectsPerEpisode; ++i) {
    e.objects[i].object_id = scene[i];
    if (scene[i] == target.id) e.target_slot = i;
  }
  if (mode == Mode::Hard) place_hard(config, rng, e);
  else place_easy_or_medium(config, mode, catalog, rng, e);
  return e;
}

}  // namespace raygate
