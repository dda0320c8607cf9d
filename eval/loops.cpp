#include "eval/loops.hpp"

#include <cmath>

#include "generator/world.hpp"

namespace raygate {

namespace {

bool same_pose(const Pose& a, const Pose& b) {
  constexpr double kTolerance = 1e-6;
  // Compare headings on the circle: pi and -pi are one heading.
  const double turn = wrap_angle(a.heading - b.heading);
  return std::abs(a.x - b.x) < kTolerance && std::abs(a.y - b.y) < kTolerance && std::abs(turn) < kTolerance;
}

}  // namespace

bool revisits_a_pose(const std::vector<StepTrace>& steps) {
  // At most T = 30 states per episode: the quadratic scan is cheaper than hashing doubles.
  for (size_t i = 0; i < steps.size(); ++i)
    for (size_t j = i + 1; j < steps.size(); ++j)
      if (same_pose(steps[i].pose, steps[j].pose)) return true;
  return false;
}

void LoopCounter::consume(EpisodeTrace&& trace) {
  if (trace.final_state.outcome == Outcome::Timeout && revisits_a_pose(trace.steps)) ++looped_timeouts_;
  if (next_) next_->consume(std::move(trace));
}

}  // namespace raygate
