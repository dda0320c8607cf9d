// The oracle: the paper's turning rule in free space, never a wrong object, accuracy per
// mode and variant, and the scan variant's fixed turn out of view (its cost per call:
// `raygate bench generate`, "render + oracle").
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>

#include "eval/accuracy.hpp"
#include "generator/seeds.hpp"
#include "oracle/oracle.hpp"

namespace raygate {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kEpisodesPerSplit = 300;

// An easy-mode episode with its objects moved: the target at (tx, ty), the wrong objects
// parked in the far corner row unless given.
Episode scene(double tx, double ty, std::vector<std::pair<double, double>> wrong = {}) {
  const EnvConfig config;
  Episode e = make_episode(config, Mode::Easy, Split::Train, episode_seed(SeedStream::Train, 0, 0));
  int w = 0;
  for (int i = 0; i < kObjectsPerEpisode; ++i) {
    if (i == e.target_slot) {
      e.objects[i].x = tx;
      e.objects[i].y = ty;
    } else if (w < static_cast<int>(wrong.size())) {
      e.objects[i].x = wrong[w].first;
      e.objects[i].y = wrong[w].second;
      ++w;
    } else {
      e.objects[i].x = 40 + 70 * (i + 1);
      e.objects[i].y = 360;
    }
  }
  return e;
}

AgentState at(double x, double y, double heading_degrees) {
  AgentState s;
  s.pose = {x, y, wrap_angle(heading_degrees * kPi / 180)};
  return s;
}

TEST(Oracle, RuleTurnsWheneverTurningReducesTheHeadingErrorElseForward) {
  const EnvConfig config;
  const Oracle oracle(config);
  const Episode e = scene(300, 150);
  const double half = config.turn_degrees / 2;
  // The target is due east of (100, 150): heading errors just inside and outside half a turn.
  EXPECT_EQ(oracle.rule(e, at(100, 150, 0)), Action::Forward);
  EXPECT_EQ(oracle.rule(e, at(100, 150, half - 1)), Action::Forward);
  EXPECT_EQ(oracle.rule(e, at(100, 150, -(half - 1))), Action::Forward);
  EXPECT_EQ(oracle.rule(e, at(100, 150, -(half + 1))), Action::TurnLeft);
  EXPECT_EQ(oracle.rule(e, at(100, 150, half + 1)), Action::TurnRight);
  // Far off the target's bearing the oracle itself turns the shorter way.
  EXPECT_EQ(oracle.action(e, at(100, 150, 0)), Action::Forward);
  EXPECT_EQ(oracle.action(e, at(100, 150, -120)), Action::TurnLeft);
  EXPECT_EQ(oracle.action(e, at(100, 150, 120)), Action::TurnRight);
  EXPECT_EQ(oracle.action(e, at(100, 150, -60)), Action::TurnLeft);
  EXPECT_EQ(oracle.action(e, at(100, 150, 60)), Action::TurnRight);
}

TEST(Oracle, LabelsAreMostlyThePlainRule) {
  // The lookahead overrides the rule only to save two actions or to succeed at all: on
  // easy maps never, on hard ones rarely (docs/world.md: 94% agreement).
  const EnvConfig config;
  const Oracle oracle(config);
  for (Mode mode : {Mode::Easy, Mode::Hard}) {
    long states = 0, same = 0;
    for (int i = 0; i < 200; ++i) {
      const Episode e = make_episode(config, mode, Split::Train, episode_seed(SeedStream::Train, 2, i));
      AgentState s = initial_state(e);
      while (!s.done()) {
        const Action a = oracle.action(e, s);
        same += a == oracle.rule(e, s);
        ++states;
        step(config, e, s, a);
      }
    }
    EXPECT_GE(same, (mode == Mode::Easy ? 1.0 : 0.9) * states) << to_string(mode);
  }
}

TEST(Oracle, NeverStepsIntoAWrongObjectInItsWay) {
  const EnvConfig config;
  for (OracleVariant v : {OracleVariant::Direct, OracleVariant::Scan}) {
    const Oracle oracle(config, v);
    // A wrong object squarely between agent and target, one step ahead of the agent's reach.
    const Episode e = scene(300, 190, {{165, 190}});
    AgentState s = at(100, 190, 0);
    ASSERT_NE(oracle.action(e, s), Action::Forward) << to_string(v);
    while (!s.done()) step(config, e, s, oracle.action(e, s));
    EXPECT_EQ(s.outcome, Outcome::Success) << to_string(v);
  }
}

TEST(Oracle, AWiderMarginPassesWrongObjectsWider) {
  // Medium maps, where neighbouring objects are 64 apart: at oracle_margin 24 the oracle
  // still always succeeds, and comes within reach + 16 of a wrong object far less often.
  std::map<double, int> near_passes;
  for (double margin : {8.0, 24.0}) {
    EnvConfig config;
    config.oracle_margin = margin;
    const Oracle oracle(config);
    for (int i = 0; i < 200; ++i) {
      const Episode e = make_episode(config, Mode::Medium, Split::Train, episode_seed(SeedStream::Train, 3, i));
      AgentState s = initial_state(e);
      double nearest = std::numeric_limits<double>::infinity();
      while (!s.done()) {
        step(config, e, s, oracle.action(e, s));
        for (int j = 0; j < kObjectsPerEpisode; ++j)
          if (j != e.target_slot)
            nearest = std::min(nearest, std::hypot(e.objects[j].x - s.pose.x, e.objects[j].y - s.pose.y));
      }
      ASSERT_EQ(s.outcome, Outcome::Success) << "margin " << margin << ", episode " << i;
      near_passes[margin] += nearest < config.reach_radius + 16;
    }
  }
  EXPECT_GT(near_passes[8], 0) << "the maps test nothing";
  EXPECT_LT(near_passes[24], near_passes[8] / 2);
}

TEST(Oracle, ReachesACornerTargetPastWrongObjectsAndWalls) {
  // The target in a corner, two wrong objects 90 from it along the walls: the way in is the
  // diagonal gap, and the walls stop the agent.
  const EnvConfig config;
  const Episode e = scene(40, 40, {{130, 40}, {40, 130}});
  for (OracleVariant v : {OracleVariant::Direct, OracleVariant::Scan}) {
    const Oracle oracle(config, v);
    for (double heading : {0.0, 90.0, 180.0, -90.0}) {
      AgentState s = at(300, 300, heading);
      while (!s.done()) step(config, e, s, oracle.action(e, s));
      EXPECT_EQ(s.outcome, Outcome::Success) << to_string(v) << " heading " << heading;
    }
  }
}

TEST(Oracle, NeverTouchesAWrongObjectEvenWhenTheTargetIsFencedOff) {
  // A third wrong object closes the gap: the reach discs and the walls fence the target
  // off, and the oracle must time out rather than end at a wrong object.
  const EnvConfig config;
  const Episode e = scene(40, 40, {{130, 40}, {110, 110}, {40, 130}});
  for (OracleVariant v : {OracleVariant::Direct, OracleVariant::Scan}) {
    const Oracle oracle(config, v);
    AgentState s = at(300, 300, 90);
    while (!s.done()) step(config, e, s, oracle.action(e, s));
    EXPECT_EQ(s.outcome, Outcome::Timeout) << to_string(v);
  }
}

TEST(Oracle, ScanTurnsLeftWhileTheTargetIsOutOfView) {
  const EnvConfig config;
  const Oracle direct(config, OracleVariant::Direct), scan(config, OracleVariant::Scan);
  const Episode e = scene(300, 150);
  // The target 100 degrees to the right: direct turns right, scan turns left (it cannot know).
  const AgentState s = at(100, 150, 100);
  ASSERT_FALSE(in_field_of_view(config, s.pose, e.target()));
  EXPECT_EQ(direct.action(e, s), Action::TurnRight);
  EXPECT_EQ(scan.action(e, s), Action::TurnLeft);
  // In view, the two agree on the paper's rule.
  const AgentState v = at(100, 150, 30);
  ASSERT_TRUE(in_field_of_view(config, v.pose, e.target()));
  EXPECT_EQ(scan.action(e, v), direct.action(e, v));
}

TEST(Oracle, BatchActAgreesWithSingleCalls) {
  const EnvConfig config;
  Oracle oracle(config);
  std::vector<Episode> episodes;
  std::vector<AgentState> states;
  for (int i = 0; i < 50; ++i) {
    episodes.push_back(make_episode(config, Mode::Hard, Split::Train, episode_seed(SeedStream::Train, 5, i)));
    states.push_back(initial_state(episodes.back()));
  }
  std::vector<Observation> batch;
  for (int i = 0; i < 50; ++i) batch.push_back({&episodes[i], &states[i], nullptr});
  std::vector<Action> actions;
  oracle.act(batch, actions);
  ASSERT_EQ(actions.size(), 50u);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(actions[i], oracle.action(episodes[i], states[i]));
  EXPECT_FALSE(oracle.needs_frames());
  EXPECT_EQ(oracle.name(), "oracle-direct");
  EXPECT_THROW(parse_oracle_variant("sideways"), std::runtime_error);
}

struct Case {
  OracleVariant variant;
  Mode mode;
};

class OracleAccuracy : public ::testing::TestWithParam<Case> {};

// At least 0.99 in every mode for direct; the scan variant's measured floor (docs/world.md:
// 0.9975 on medium, 1.0 elsewhere over 2,000 episodes) with room for sampling.
TEST_P(OracleAccuracy, ReachesTheTargetAndNeverAWrongObject) {
  const auto [variant, mode] = GetParam();
  const double floor = variant == OracleVariant::Direct ? 0.99 : 0.98;
  Oracle oracle(EnvConfig{}, variant);
  for (Split split : {Split::Train, Split::Test}) {
    EvalOptions o;
    o.mode = mode;
    o.split = split;
    o.episodes = kEpisodesPerSplit;
    o.seed = 1;
    const AccuracyReport r = evaluate_accuracy(o, oracle);
    EXPECT_GE(r.accuracy, floor) << to_string(variant) << " " << to_string(mode) << " " << to_string(split);
    EXPECT_EQ(r.wrong_object, 0u) << to_string(variant) << " " << to_string(mode) << " " << to_string(split);
  }
}

INSTANTIATE_TEST_SUITE_P(
    VariantsAndModes, OracleAccuracy,
    ::testing::Values(Case{OracleVariant::Direct, Mode::Easy}, Case{OracleVariant::Direct, Mode::Medium},
                      Case{OracleVariant::Direct, Mode::Hard}, Case{OracleVariant::Scan, Mode::Easy},
                      Case{OracleVariant::Scan, Mode::Medium}, Case{OracleVariant::Scan, Mode::Hard}),
    [](const auto& info) {
      return std::string(to_string(info.param.variant)) + "_" + to_string(info.param.mode);
    });

}  // namespace
}  // namespace raygate
