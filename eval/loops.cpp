#include "eval/loops.hpp"

#include <cmath>

namespace raygate {

namespace {

constexpr double kPi = 3.14159265358979323846;

bool same_pose(const Pose& a, const Pose& b) {
  constexpr double kTolerance = 1e-6;
  // Headings are wrapped to (-pi, pi]: compare on the circle.
  const double turn = std::remainder(a.heading - b.heading, 2 * kPi);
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
