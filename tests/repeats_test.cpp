// Repeated states: a learner that sways between two poses in a DAgger round records the
// same rows until T; --drop-repeats trains on each distinct sample of an episode once.
#include <gtest/gtest.h>

#include <cmath>

#include "generator/recorder.hpp"
#include "generator/world.hpp"
#include "oracle/oracle.hpp"
#include "tests/scratch_test.hpp"
#include "tests/swaying_policy.hpp"
#include "train/repeats.hpp"
#include "train/trainer.hpp"
#include "tests/earlier_settings.hpp"

namespace raygate::train {
namespace {

class RepeatsTest : public ScratchTest {
 protected:
  RepeatsTest() : ScratchTest("repeats") {}
  static constexpr int kEpisodes = 6;

  // kEpisodes easy episodes at 64x48 into folder `name`: the swaying learner acting alone
  // (beta 0), or the oracle (no learner).
  std::string record(const std::string& name, bool swaying) {
    GenerateOptions g;
    g.config.width = 64;
    g.config.height = 48;
    g.episodes = kEpisodes;
    g.seed = 4;
    g.threads = 1;
    g.out_dir = path(name);
    Oracle oracle(g.config);
    Swaying learner;
    record_shard(g, oracle, swaying ? &learner : nullptr, swaying ? 0.0 : 1.0, swaying ? 2 : 0);
    return g.out_dir;
  }
};

TEST_F(RepeatsTest, ASwayKeepsItsDistinctStatesOnly) {
  const TrainingData data({record("sway", true)});
  const int T = EnvConfig{}.max_steps;
  ASSERT_EQ(data.num_states(), static_cast<size_t>(kEpisodes * T));  // every episode times out
  const auto all = data.all_states();

  // Two poses per episode (the start, and one turn left of it), so two distinct frames.
  const auto kept = without_repeats(data, all);
  ASSERT_EQ(kept.size(), static_cast<size_t>(kEpisodes * 2));
  for (size_t i = 0; i < kept.size(); ++i) {
    EXPECT_EQ(data.step(kept[i]).step, i % 2) << "the first visits are kept, in order";
    EXPECT_EQ(data.step(kept[i]).episode, i / 2);
  }
}

TEST_F(RepeatsTest, OracleEpisodesHaveNone) {
  const TrainingData data({record("oracle", false)});
  const auto all = data.all_states();
  EXPECT_EQ(without_repeats(data, all), all);
}

TEST_F(RepeatsTest, TheTrainerLeavesThemOutOfBothSides) {
  TrainOptions o;
  o.config = test::earlier_train_settings();
  o.data = {record("sway", true)};
  o.out = path("c.h5");
  o.config.epochs = 1;
  o.config.batch = 4;
  o.threads = 1;
  o.config.val_fraction = 0.34;  // two of the six episodes
  o.progress = false;
  o.config.drop_repeats = true;
  const TrainResult r = train(o);
  EXPECT_EQ(r.train_states + r.validation_states, static_cast<size_t>(kEpisodes * 2));
  EXPECT_EQ(r.validation_states, 4u);
  EXPECT_EQ(r.repeats_dropped, static_cast<size_t>(kEpisodes * (EnvConfig{}.max_steps - 2)));
  // A resume must keep the setting.
  o.resume = o.out;
  o.config.epochs = 2;
  o.config.drop_repeats = false;
  EXPECT_THROW(train(o), std::exception);
}

}  // namespace
}  // namespace raygate::train
