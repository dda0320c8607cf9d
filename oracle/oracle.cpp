#include "oracle/oracle.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <stdexcept>
#include <unordered_map>

namespace raygate {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kNever = std::numeric_limits<int>::max();
// Inside a clearance disc the aim points this far outward of the disc's tangent.
constexpr double kOutward = kPi / 12;
// The lookahead overrides the rule only when that saves more than this many actions.
constexpr int kDetourSlack = 1;
// The search fallback gives up after this many expanded states (under a millisecond; the
// largest successful search in 2,000 episodes per mode expanded about 500).
constexpr int kSearchBudget = 5000;

// Cheaper than std::hypot and std::remainder (glibc's are careful about overflow and exact
// halves, which the oracle's geometry does not need); the world's own step decides what
// happens, so these only steer.
inline double distance(double dx, double dy) { return std::sqrt(dx * dx + dy * dy); }
inline double wrap(double a) {  // into (-pi, pi], for angles within a few turns of it
  while (a > kPi) a -= 2 * kPi;
  while (a <= -kPi) a += 2 * kPi;
  return a;
}

}  // namespace

const char* to_string(OracleVariant v) {
  switch (v) {
    case OracleVariant::Direct: return "direct";
    case OracleVariant::Scan: return "scan";
  }
  return "?";
}

OracleVariant parse_oracle_variant(const std::string& s) {
  if (s == "direct") return OracleVariant::Direct;
  if (s == "scan") return OracleVariant::Scan;
  throw std::runtime_error("unknown oracle variant '" + s + "' (expected direct or scan)");
}

Oracle::Oracle(const EnvConfig& config, OracleVariant variant, const Catalog& catalog)
    : config_(config),
      variant_(variant),
      catalog_(&catalog),
      turn_(config.turn_degrees * kPi / 180),
      clearance_(config.reach_radius + config.oracle_margin) {
  config_.validate();
}

std::string Oracle::name() const { return std::string("oracle-") + to_string(variant_); }

double Oracle::aim_heading(const Episode& e, const Pose& p) const {
  const Placement& target = e.target();
  const double tx = target.x - p.x, ty = target.y - p.y;
  const double d = distance(tx, ty);
  const double to_target = std::atan2(ty, tx);
  if (d <= 0) return p.heading;
  const double ux = tx / d, uy = ty / d;
  // The straight path need only enter the target's reach disc, so it is checked that far.
  const double length = std::max(0.0, d - config_.reach_radius);

  // Does the segment from p along (dx, dy) of `len` cross a wrong object's clearance disc?
  // Returns the first such slot along the way, or -1.
  auto first_blocker = [&](double dx, double dy, double len, int skip) {
    int block = -1;
    double block_along = std::numeric_limits<double>::infinity();
    for (int j = 0; j < kObjectsPerEpisode; ++j) {
      if (j == e.target_slot || j == skip) continue;
      const double wx = e.objects[j].x - p.x, wy = e.objects[j].y - p.y;
      const double along = std::clamp(wx * dx + wy * dy, 0.0, len);
      const double cx = wx - along * dx, cy = wy - along * dy;
      if (cx * cx + cy * cy < clearance_ * clearance_ && along < block_along) {
        block = j;
        block_along = along;
      }
    }
    return block;
  };

  const int block = first_blocker(ux, uy, length, -1);
  if (block < 0) return to_target;

  // Aim at a tangent of the blocking disc: the side nearer the target's bearing, unless
  // that tangent leads out of the room or into another disc and the other does not.
  const double wx = e.objects[block].x - p.x, wy = e.objects[block].y - p.y;
  const double rho = distance(wx, wy);
  const double to_blocker = std::atan2(wy, wx);
  const double half = rho > clearance_ ? std::asin(clearance_ / rho) : kPi / 2 + kOutward;
  const double reach = rho > clearance_ ? std::sqrt(rho * rho - clearance_ * clearance_) : config_.step_length;
  double sides[2] = {wrap(to_blocker + half), wrap(to_blocker - half)};
  if (std::abs(wrap(sides[1] - to_target)) < std::abs(wrap(sides[0] - to_target)))
    std::swap(sides[0], sides[1]);
  auto usable = [&](double heading) {
    const double dx = std::cos(heading), dy = std::sin(heading);
    const double ex = p.x + reach * dx, ey = p.y + reach * dy;
    const double lo = config_.agent_radius, hi = config_.room_size - config_.agent_radius;
    if (ex < lo || ex > hi || ey < lo || ey > hi) return false;
    return first_blocker(dx, dy, reach, block) < 0;
  };
  if (!usable(sides[0]) && usable(sides[1])) return sides[1];
  return sides[0];
}

Action Oracle::rule(const Episode& e, const AgentState& s) const {
  if (variant_ == OracleVariant::Scan && !in_field_of_view(config_, s.pose, e.target(), *catalog_))
    return Action::TurnLeft;
  const double error = wrap(aim_heading(e, s.pose) - s.pose.heading);
  // Turn whenever turning reduces the heading error: |error - turn| < |error|.
  if (error > turn_ / 2) return Action::TurnLeft;
  if (error < -turn_ / 2) return Action::TurnRight;
  const Pose next = next_pose(config_, s.pose, Action::Forward);
  const int reached = reached_object(config_, e, next.x, next.y);
  const bool blocked = (reached >= 0 && reached != e.target_slot) || (next.x == s.pose.x && next.y == s.pose.y);
  if (!blocked) return Action::Forward;
  return error >= 0 ? Action::TurnLeft : Action::TurnRight;
}

int Oracle::actions_to_success(const Episode& e, AgentState s, Action first, int give_up) const {
  const int start = s.steps;
  step(config_, e, s, first);
  while (!s.done()) {
    if (s.steps - start >= give_up) return kNever;
    if (s.steps + forward_steps_needed(e, s.pose) > config_.max_steps) return kNever;  // out of time
    step(config_, e, s, rule(e, s));
  }
  return s.outcome == Outcome::Success ? s.steps - start : kNever;
}

int Oracle::forward_steps_needed(const Episode& e, const Pose& p) const {
  // Each forward step moves at most step_length, walls or not.
  const double d = distance(e.target().x - p.x, e.target().y - p.y);
  return d <= config_.reach_radius
             ? 0
             : static_cast<int>(std::ceil((d - config_.reach_radius) / config_.step_length - 1e-9));
}

int Oracle::lower_bound(const Episode& e, const Pose& p) const {
  const double dx = e.target().x - p.x, dy = e.target().y - p.y;
  const double d = distance(dx, dy);
  if (d <= config_.reach_radius) return 0;
  // Each forward step closes at most step_length; the heading must come within the angle
  // the reach disc subtends before the steps can end inside it.
  const int forward = static_cast<int>(std::ceil((d - config_.reach_radius) / config_.step_length - 1e-9));
  const double error = std::abs(wrap(std::atan2(dy, dx) - p.heading));
  const double tolerance = std::asin(config_.reach_radius / d);
  const int turns = error > tolerance ? static_cast<int>(std::ceil((error - tolerance) / turn_ - 1e-9)) : 0;
  return forward + turns;
}

Action Oracle::action(const Episode& e, const AgentState& s) const {
  if (s.done()) return Action::Forward;  // ignored by the world
  if (variant_ == OracleVariant::Scan && !in_field_of_view(config_, s.pose, e.target(), *catalog_))
    return Action::TurnLeft;
  const Action base = rule(e, s);
  // Too far to arrive before the step limit whatever is done (a learner's detour in DAgger):
  // the rule's action is the label.
  if (s.steps + forward_steps_needed(e, s.pose) > config_.max_steps) return base;
  const int base_count = actions_to_success(e, s, base, kNever);
  const int lower = lower_bound(e, s.pose);
  if (base_count <= lower + kDetourSlack) return base;
  // Deviate from the rule only to save more than kDetourSlack actions (or to succeed at
  // all): the labels stay the plain rule wherever it does about as well, which is what a
  // learner can imitate from the frame.
  Action best = base;
  int best_count = base_count == kNever ? kNever : base_count - kDetourSlack;
  for (Action a : {Action::TurnLeft, Action::TurnRight, Action::Forward}) {
    if (a == base) continue;
    const int count = actions_to_success(e, s, a, best_count);
    if (count < best_count) {
      best = a;
      best_count = count;
    }
  }
  if (best != base || base_count != kNever) return best;
  // The rule fails after every first action (a tight cluster of wrong objects, a corner):
  // search action sequences instead. Rare, so its cost hardly moves the average.
  return search(e, s).value_or(base);
}

std::optional<Action> Oracle::search(const Episode& e, const AgentState& start) const {
  // A* over action sequences with the exact world step; f = actions so far + lower_bound.
  struct Node {
    AgentState state;
    Action first;
  };
  struct Entry {
    int f;
    int order;  // insertion order: ties pop first-in, so the search is deterministic
    int node;
    bool operator<(const Entry& o) const { return f != o.f ? f > o.f : order > o.order; }
  };
  std::vector<Node> nodes;
  std::priority_queue<Entry> open;
  std::unordered_map<uint64_t, int> best_steps;  // quantised pose -> fewest steps seen
  auto key = [](const Pose& p) {
    const auto q = [](double v, double scale) { return static_cast<uint64_t>(std::llround(v * scale) & 0xFFFFF); };
    return q(p.x, 4) << 40 | q(p.y, 4) << 20 | q(p.heading, 1000);
  };
  auto push = [&](const AgentState& s, Action first) {
    const int h = s.outcome == Outcome::Success ? 0 : lower_bound(e, s.pose);
    if (s.outcome == Outcome::Running) {
      if (s.steps + h > config_.max_steps) return;  // cannot succeed in time
      auto [it, fresh] = best_steps.try_emplace(key(s.pose), s.steps);
      if (!fresh && it->second <= s.steps) return;
      it->second = s.steps;
    } else if (s.outcome != Outcome::Success) {
      return;
    }
    nodes.push_back({s, first});
    open.push({s.steps + h, static_cast<int>(nodes.size()) - 1, static_cast<int>(nodes.size()) - 1});
  };
  for (Action a : {Action::TurnLeft, Action::TurnRight, Action::Forward}) {
    AgentState s = start;
    step(config_, e, s, a);
    push(s, a);
  }
  for (int expanded = 0; !open.empty() && expanded < kSearchBudget; ++expanded) {
    const Node node = nodes[open.top().node];
    open.pop();
    if (node.state.outcome == Outcome::Success) return node.first;
    const bool blind = variant_ == OracleVariant::Scan &&
                       !in_field_of_view(config_, node.state.pose, e.target(), *catalog_);
    for (Action a : {Action::TurnLeft, Action::TurnRight, Action::Forward}) {
      if (blind && a != Action::TurnLeft) continue;  // the scan variant's rule out of view
      AgentState s = node.state;
      step(config_, e, s, a);
      push(s, node.first);
    }
  }
  return std::nullopt;
}

void Oracle::act(const std::vector<Observation>& batch, std::vector<Action>& actions) {
  actions.resize(batch.size());
  for (size_t i = 0; i < batch.size(); ++i) actions[i] = action(*batch[i].episode, *batch[i].state);
}

}  // namespace raygate
