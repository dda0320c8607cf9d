// Mirrored training states: the left-right mirror of a frame is the frame of the mirrored
// world, and the direct oracle labels the mirrored world with the other turn, so a
// mirrored frame with swapped turn labels is a true demonstration. These tests check the
// symmetry the augmentation relies on, the frame and label transform, and that training
// with it stays deterministic and resumable.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <functional>

#include "bench/train_memory_bench.hpp"
#include "generator/config.hpp"
#include "generator/episode.hpp"
#include "generator/seeds.hpp"
#include "generator/world.hpp"
#include "oracle/demonstrations.hpp"
#include "oracle/oracle.hpp"
#include "train/batches.hpp"
#include "train/checkpoint.hpp"
#include "train/dagger.hpp"
#include "train/trainer.hpp"
#include "tests/scratch_test.hpp"
#include "tests/earlier_settings.hpp"

namespace raygate {
namespace {

namespace fs = std::filesystem;

// The world reflected in the room's midline y = room/2: positions y -> room - y, headings
// h -> -h. The square room maps onto itself, left turns become right turns.
Episode mirrored(const Episode& e, const EnvConfig& c) {
  Episode m = e;
  for (auto& p : m.objects) p.y = c.room_size - p.y;
  m.start.y = c.room_size - e.start.y;
  m.start.heading = wrap_angle(-e.start.heading);
  return m;
}

AgentState mirrored(const AgentState& s, const EnvConfig& c) {
  AgentState m = s;
  m.pose.y = c.room_size - s.pose.y;
  m.pose.heading = wrap_angle(-s.pose.heading);
  return m;
}

Action swapped(Action a) {
  return a == Action::TurnLeft ? Action::TurnRight : a == Action::TurnRight ? Action::TurnLeft : a;
}

TEST(Mirror, TheDirectOraclesLabelsAreMirrorSymmetric) {
  const EnvConfig config;
  const Oracle oracle(config, OracleVariant::Direct);
  for (Mode mode : {Mode::Easy, Mode::Medium, Mode::Hard}) {
    int states = 0, symmetric = 0;
    for (uint64_t i = 0; i < 200; ++i) {
      const Episode e = make_episode(config, mode, Split::Train, episode_seed(SeedStream::Train, 5, i));
      const Episode m = mirrored(e, config);
      AgentState s = initial_state(e);
      while (!s.done()) {
        const Action a = oracle.action(e, s);
        ++states;
        symmetric += oracle.action(m, mirrored(s, config)) == swapped(a);
        step(config, e, s, a);
      }
    }
    // Exact ties (a target dead ahead and blocked, equal detours either way) break one way.
    EXPECT_GE(symmetric, 0.99 * states) << to_string(mode) << ": " << symmetric << " of " << states;
  }
}

TEST(Mirror, TheScanOracleIsNotSymmetricSoTheLoopsRefuseIt) {
  train::DaggerOptions o;
  o.out_dir = "run";
  o.train.mirror = true;
  o.oracle = "scan";
  try {
    o.validate();
    FAIL() << "mirror with the scan oracle was accepted";
  } catch (const train::SettingError& e) {  // the command line names it --mirror
    EXPECT_EQ(e.key(), "mirror");
    EXPECT_NE(std::string(e.what()).find("mirror needs the direct oracle"), std::string::npos) << e.what();
  }
  o.oracle = "direct";
  EXPECT_NO_THROW(o.validate());
}

TEST(Mirror, MirrorFrameReversesEveryRow) {
  const int h = 3, w = 5;
  std::vector<uint8_t> frame(h * w * 3), original;
  for (size_t i = 0; i < frame.size(); ++i) frame[i] = static_cast<uint8_t>(i * 7 + 1);
  original = frame;
  train::mirror_frame(frame.data(), h, w);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c)
        EXPECT_EQ(frame[(y * w + x) * 3 + c], original[(y * w + (w - 1 - x)) * 3 + c]) << y << "," << x;
  train::mirror_frame(frame.data(), h, w);
  EXPECT_EQ(frame, original);
  EXPECT_EQ(train::mirror_label(0), 1);
  EXPECT_EQ(train::mirror_label(1), 0);
  EXPECT_EQ(train::mirror_label(2), 2);
}

TEST(Mirror, ThePlanIsAFairCoinFixedBySeedAndEpoch) {
  const auto a = train::mirror_plan(10000, 3, 0);
  EXPECT_EQ(a, train::mirror_plan(10000, 3, 0));
  EXPECT_NE(a, train::mirror_plan(10000, 3, 1));
  EXPECT_NE(a, train::mirror_plan(10000, 4, 0));
  size_t ones = 0;
  for (uint8_t m : a) {
    ASSERT_LE(m, 1);
    ones += m;
  }
  EXPECT_NEAR(static_cast<double>(ones), 5000.0, 4 * 50.0);  // 4 standard deviations
}

class MirrorTraining : public ScratchTest {
 protected:
  MirrorTraining() : ScratchTest("mirror") {}
  void SetUp() override {
    ScratchTest::SetUp();
    bench::write_synthetic_shard((dir_ / "d").string(), "shard-0", bench::SyntheticDataOptions{6, 6, 48, 64, 1});
  }
  train::TrainOptions options(const std::string& out) const {
    train::TrainOptions o;
    o.config = test::earlier_train_settings();
    o.data = {(dir_ / "d").string()};
    o.out = (dir_ / out).string();
    o.config.epochs = 2;
    o.config.batch = 8;
    o.threads = 1;
    o.config.lr = 3e-4;
    o.config.val_fraction = 0.2;
    o.seed = 3;
    o.progress = false;
    o.config.mirror = true;
    return o;
  }
};

TEST_F(MirrorTraining, BatchesShowFlaggedStatesMirroredWithSwappedTurns) {
  train::TrainingData data({(dir_ / "d").string()});
  const auto states = data.all_states();
  std::vector<uint8_t> flags(states.size());
  for (size_t i = 0; i < flags.size(); ++i) flags[i] = i % 3 == 0;
  train::BatchPlan as_recorded, mirrored;
  as_recorded.states = mirrored.states = states;
  as_recorded.batch_size = mirrored.batch_size = 5;
  as_recorded.prefetch = false;
  mirrored.mirrored = flags;
  train::BatchStream plain(data, as_recorded), flipped(data, mirrored);
  train::Batch a, b;
  size_t seen = 0;
  int turns_swapped = 0;
  const int h = data.height(), w = data.width();
  while (plain.next(a)) {
    ASSERT_TRUE(flipped.next(b));
    for (int i = 0; i < a.size; ++i, ++seen) {
      const float* pa = a.images.data() + static_cast<size_t>(i) * h * w * 3;
      const float* pb = b.images.data() + static_cast<size_t>(i) * h * w * 3;
      const bool m = flags[seen];
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          ASSERT_EQ(pb[(y * w + x) * 3 + 1], pa[(y * w + (m ? w - 1 - x : x)) * 3 + 1]) << seen;
      EXPECT_EQ(b.labels[i], m ? train::mirror_label(a.labels[i]) : a.labels[i]);
      turns_swapped += m && a.labels[i] != 2;
      EXPECT_EQ(b.tokens[i], a.tokens[i]);
    }
  }
  EXPECT_EQ(seen, states.size());
  EXPECT_GT(turns_swapped, 0);  // the synthetic labels include turns
  as_recorded.mirrored = {1, 0};
  EXPECT_THROW(train::BatchStream(data, as_recorded), std::invalid_argument);
}

TEST_F(MirrorTraining, ChangesTheRunButStaysDeterministicAndResumable) {
  train::TrainOptions o = options("mirror.h5");
  train::train(o);
  train::TrainOptions again = options("again.h5");
  train::train(again);
  train::TrainOptions plain = options("plain.h5");
  plain.config.mirror = false;
  train::train(plain);
  const auto m = train::load_checkpoint(o.out), m2 = train::load_checkpoint(again.out),
             p = train::load_checkpoint(plain.out);
  EXPECT_EQ(m.parameters.back().values, m2.parameters.back().values);
  EXPECT_NE(m.parameters.back().values, p.parameters.back().values);
  // The checkpoint records the flag; resuming with the other setting is refused.
  EXPECT_EQ(train::TrainOptions::from_json(m.train_config_json).config.mirror, true);
  plain.resume = plain.out;
  plain.config.mirror = true;
  plain.config.epochs = 3;
  try {
    train::train(plain);
    FAIL() << "resume with another --mirror was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("--mirror"), std::string::npos) << e.what();
  }
}

TEST_F(MirrorTraining, RefusesDataLabelledByTheScanOracle) {
  GenerateOptions g;
  g.config.width = 64;
  g.config.height = 48;
  g.episodes = 4;
  g.seed = 2;
  g.threads = 1;
  g.oracle = "scan";
  g.out_dir = (dir_ / "scan").string();
  const std::string shard = generate_shard(g).shard;
  train::TrainOptions o = options("scan.h5");
  o.data = {g.out_dir};
  try {
    train::train(o);
    FAIL() << "mirrored training on scan-oracle data was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), shard + ": labelled by oracle-scan, whose labels are not mirror-symmetric: "
                                             "mirroring (on by default) needs the direct oracle's data; give --no-mirror");
  }
  EXPECT_FALSE(fs::exists(o.out));
  o.config.mirror = false;  // without the mirror the same data trains
  o.config.epochs = 1;
  EXPECT_NO_THROW(train::train(o));
}

}  // namespace
}  // namespace raygate
