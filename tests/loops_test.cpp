// Loops: timeouts that came back to a pose are counted apart from the ones that kept moving
// (a search), and `raygate eval` reports the count.
#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "eval/accuracy.hpp"
#include "eval/loops.hpp"
#include "tests/swaying_policy.hpp"

namespace raygate {
namespace {

StepTrace at(double x, double y, double heading) {
  StepTrace s;
  s.pose = {x, y, heading};
  return s;
}

TEST(Loops, APoseRevisitedIsALoop) {
  const double turn = 25 * M_PI / 180;
  EXPECT_TRUE(revisits_a_pose({at(128, 192, 0), at(128, 192, turn), at(128, 192, 0)}));
  EXPECT_FALSE(revisits_a_pose({at(128, 192, 0), at(158, 192, 0), at(188, 192, 0)}));
  // Same place, another heading: not the same state.
  EXPECT_FALSE(revisits_a_pose({at(128, 192, 0), at(128, 192, turn), at(128, 192, 2 * turn)}));
  // pi and -pi are one heading.
  EXPECT_TRUE(revisits_a_pose({at(10, 20, M_PI), at(40, 20, 0), at(10, 20, -M_PI)}));
  EXPECT_FALSE(revisits_a_pose({}));
}

// Always turns left: 25 degrees a step comes back to its heading only after 72 steps, past T = 30.
class Spinning final : public Policy {
 public:
  void act(const std::vector<Observation>& batch, std::vector<Action>& actions) override {
    actions.assign(batch.size(), Action::TurnLeft);
  }
  bool needs_frames() const override { return false; }
  std::string name() const override { return "spinning"; }
};

EvalOptions options() {
  EvalOptions o;
  o.mode = Mode::Easy;
  o.episodes = 20;
  o.seed = 3;
  o.threads = 1;
  return o;
}

TEST(Loops, EvaluationCountsLoopedTimeoutsOnly) {
  Swaying swaying;
  const AccuracyReport swayed = evaluate_accuracy(options(), swaying);
  EXPECT_EQ(swayed.timeouts, 20u);
  EXPECT_EQ(swayed.looped_timeouts, 20u);
  EXPECT_DOUBLE_EQ(swayed.looped_timeout_rate, 1.0);
  EXPECT_DOUBLE_EQ(swayed.to_json().at("looped_timeout_rate").get<double>(), 1.0);
  EXPECT_NE(swayed.to_text().find("in a loop, a pose revisited: 1.0000"), std::string::npos) << swayed.to_text();

  Spinning spinning;
  ASSERT_DOUBLE_EQ(options().config.turn_degrees, 25.0);
  const AccuracyReport spun = evaluate_accuracy(options(), spinning);
  EXPECT_EQ(spun.timeouts, 20u);
  EXPECT_EQ(spun.looped_timeouts, 0u);
  EXPECT_DOUBLE_EQ(spun.looped_timeout_rate, 0.0);
}

}  // namespace
}  // namespace raygate
