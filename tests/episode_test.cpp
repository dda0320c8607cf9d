// Episodes: exactly one fitting object, no duplicates, the modes' geometry, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "generator/episode.hpp"
#include "generator/seeds.hpp"
#include "generator/world.hpp"

namespace raygate {
namespace {

constexpr int kSeedsPerMode = 100000;

std::vector<const ObjectKind*> scene_of(const Episode& e) {
  std::vector<const ObjectKind*> scene;
  for (const auto& p : e.objects) scene.push_back(&Catalog::standard().object(p.object_id));
  return scene;
}

class EveryMode : public ::testing::TestWithParam<Mode> {};

TEST_P(EveryMode, ExactlyOneObjectFitsAndNoneRepeats) {
  const EnvConfig config;
  const auto& catalog = Catalog::standard();
  std::map<int, int> per_instruction;
  for (Split split : {Split::Train, Split::Test}) {
    const auto stream = split == Split::Train ? SeedStream::Train : SeedStream::ZslEval;
    for (int i = 0; i < kSeedsPerMode / 2; ++i) {
      const Episode e = make_episode(config, GetParam(), split, episode_seed(stream, 7, i));
      const auto scene = scene_of(e);
      const auto& d = catalog.instruction(e.instruction_id).description;
      ASSERT_EQ(catalog.instruction(e.instruction_id).split, split);
      int fitting = 0;
      std::set<int> ids;
      for (int s = 0; s < kObjectsPerEpisode; ++s) {
        ids.insert(e.objects[s].object_id);
        if (fits(d, *scene[s], scene)) {
          ++fitting;
          ASSERT_EQ(s, e.target_slot) << "seed " << e.seed;
        }
      }
      ASSERT_EQ(fitting, 1) << "seed " << e.seed << " " << catalog.instruction(e.instruction_id).text;
      ASSERT_EQ(ids.size(), 5u) << "an object appears twice, seed " << e.seed;
      ++per_instruction[e.instruction_id];
    }
  }
  EXPECT_EQ(per_instruction.size(), 70u) << "every instruction is drawn";
}

TEST_P(EveryMode, GeometryFollowsTheMode) {
  const EnvConfig config;
  for (int i = 0; i < kSeedsPerMode; ++i) {
    const Episode e = make_episode(config, GetParam(), Split::Train, episode_seed(SeedStream::Train, 3, i));
    for (int s = 0; s < kObjectsPerEpisode; ++s) {
      const Placement& p = e.objects[s];
      ASSERT_GT(std::hypot(p.x - e.start.x, p.y - e.start.y), config.reach_radius);
      switch (GetParam()) {
        case Mode::Easy:
          ASSERT_EQ(p.x, 256);
          ASSERT_EQ(p.y, 192 + 64 * (s - 2));
          ASSERT_TRUE(in_field_of_view(config, e.start, p));
          break;
        case Mode::Medium:
          ASSERT_GE(p.x, 192);
          ASSERT_LT(p.x, 352);
          ASSERT_EQ(p.y, 192 + 64 * (s - 2));
          ASSERT_TRUE(in_field_of_view(config, e.start, p)) << "seed " << e.seed << " slot " << s;
          break;
        case Mode::Hard:
          ASSERT_GE(p.x, 32);
          ASSERT_LE(p.x, 352);
          ASSERT_GE(p.y, 32);
          ASSERT_LE(p.y, 352);
          ASSERT_GE(std::hypot(p.x - e.start.x, p.y - e.start.y), 90);
          for (int t = 0; t < s; ++t)
            ASSERT_GE(std::hypot(p.x - e.objects[t].x, p.y - e.objects[t].y), 90) << "seed " << e.seed;
          break;
      }
    }
    if (GetParam() == Mode::Hard) {
      const double quarter = e.start.heading / (M_PI / 2);
      ASSERT_NEAR(quarter, std::round(quarter), 1e-12);
    } else {
      ASSERT_EQ(e.start.x, 128);
      ASSERT_EQ(e.start.y, 192);
      ASSERT_EQ(e.start.heading, 0);
    }
  }
}

TEST_P(EveryMode, SameSeedSameEpisode) {
  const EnvConfig config;
  for (uint64_t i = 0; i < 100; ++i) {
    const uint64_t seed = episode_seed(SeedStream::MtEval, 11, i);
    const Episode a = make_episode(config, GetParam(), Split::Train, seed);
    const Episode b = make_episode(config, GetParam(), Split::Train, seed);
    EXPECT_EQ(a.instruction_id, b.instruction_id);
    EXPECT_EQ(a.target_slot, b.target_slot);
    for (int s = 0; s < kObjectsPerEpisode; ++s) {
      EXPECT_EQ(a.objects[s].object_id, b.objects[s].object_id);
      EXPECT_EQ(a.objects[s].x, b.objects[s].x);
      EXPECT_EQ(a.objects[s].y, b.objects[s].y);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, EveryMode, ::testing::Values(Mode::Easy, Mode::Medium, Mode::Hard),
                         [](const auto& info) { return std::string(to_string(info.param)); });

TEST(Seeds, StreamsNeverShareASeed) {
  // The stream is in the top byte; run seed and index fill disjoint bits below it.
  std::set<uint64_t> seen;
  for (SeedStream s : {SeedStream::Train, SeedStream::MtEval, SeedStream::ZslEval})
    for (uint64_t run : {uint64_t{0}, uint64_t{1}, uint64_t{4294967295}})
      for (uint64_t i : {uint64_t{0}, uint64_t{1}, kMaxEpisodesPerRun - 1}) {
        const uint64_t seed = episode_seed(s, run, i);
        const EpisodeSeedParts parts = episode_seed_parts(seed);
        EXPECT_EQ(parts.stream, s);
        EXPECT_EQ(parts.run_seed, run);
        EXPECT_EQ(parts.index, i);
        EXPECT_TRUE(seen.insert(seed).second);
      }
  EXPECT_THROW(episode_seed(SeedStream::Train, 0, kMaxEpisodesPerRun), std::invalid_argument);
  EXPECT_THROW(episode_seed(SeedStream::Train, 1ull << 32, 0), std::invalid_argument);
  EXPECT_THROW(episode_seed_parts(12345), std::invalid_argument);
}

TEST(World, TurnsMovesWallsAndEndings) {
  EnvConfig config;
  Episode e = make_episode(config, Mode::Easy, Split::Train, episode_seed(SeedStream::Train, 0, 0));
  AgentState s = initial_state(e);
  step(config, e, s, Action::TurnLeft);
  EXPECT_NEAR(s.pose.heading, config.turn_degrees * M_PI / 180, 1e-12);
  step(config, e, s, Action::TurnRight);
  EXPECT_NEAR(s.pose.heading, 0, 1e-12);
  // Walking into the wall behind: the agent stops agent_radius from it.
  for (int i = 0; i < 6; ++i) step(config, e, s, Action::TurnLeft);
  for (int i = 0; i < 10; ++i) step(config, e, s, Action::Forward);
  EXPECT_NEAR(s.pose.x, config.agent_radius, 1e-9);
  EXPECT_EQ(s.outcome, Outcome::Running);
  for (int i = 0; i < 20; ++i) step(config, e, s, Action::TurnLeft);
  EXPECT_EQ(s.outcome, Outcome::Timeout);
  EXPECT_EQ(s.steps, config.max_steps);
  // Walking straight from the easy start reaches the middle object (slot 2).
  AgentState t = initial_state(e);
  while (!t.done()) step(config, e, t, Action::Forward);
  EXPECT_EQ(t.reached_slot, 2);
  EXPECT_EQ(t.outcome, e.target_slot == 2 ? Outcome::Success : Outcome::WrongObject);
  const double d = std::hypot(t.pose.x - e.objects[2].x, t.pose.y - e.objects[2].y);
  EXPECT_LE(d, config.reach_radius);
}

TEST(Config, ValidatesAndRoundTrips) {
  EnvConfig c;
  c.turn_degrees = 15;
  EXPECT_EQ(EnvConfig::from_json(c.to_json()).turn_degrees, 15);
  EXPECT_THROW(EnvConfig::from_json({{"widht", 10}}), std::invalid_argument);
  EXPECT_THROW(EnvConfig::from_json({{"width", -3}}), std::invalid_argument);
  EXPECT_THROW(EnvConfig::from_json({{"step_length", "x"}}), std::invalid_argument);
  // The oracle's margin is written only when it is not the default, so the files made
  // before the key existed (shards, checkpoints, cached cells) still compare equal.
  EXPECT_FALSE(EnvConfig{}.to_json().contains("oracle_margin"));
  c.oracle_margin = 24;
  EXPECT_EQ(c.to_json()["oracle_margin"], 24);
  EXPECT_EQ(EnvConfig::from_json(c.to_json()).oracle_margin, 24);
  EXPECT_THROW(EnvConfig::from_json({{"oracle_margin", -1}}), std::invalid_argument);
}

}  // namespace
}  // namespace raygate
