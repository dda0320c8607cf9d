// Lockstep rollouts and the DAgger mixture: the same results in episode order for any
// thread count, batch size and parallelism; frames handed to policies that read them; labels
// from the oracle whoever acts; the mixture's coin deterministic with the right share.
#include <gtest/gtest.h>

#include <cstring>
#include <stdexcept>

#include "generator/mixture_policy.hpp"
#include "generator/renderer.hpp"
#include "generator/rollout.hpp"
#include "generator/seeds.hpp"
#include "oracle/oracle.hpp"

namespace raygate {
namespace {

EpisodeSource hard_episodes(const EnvConfig& config, uint64_t seed) {
  return [config, seed](size_t i) {
    return make_episode(config, Mode::Hard, Split::Train, episode_seed(SeedStream::Train, seed, i));
  };
}

// Collects every trace it is given, checking they arrive in episode order.
class CollectingSink final : public RolloutSink {
 public:
  void consume(EpisodeTrace&& t) override {
    EXPECT_EQ(t.index, traces.size()) << "episodes reach the sink in order";
    traces.push_back(std::move(t));
  }
  std::vector<EpisodeTrace> traces;
};

// A learner stand-in that reads frames: it checks a frame is there, and its action is a
// deterministic function of the frame's bytes.
class FrameHashPolicy final : public Policy {
 public:
  explicit FrameHashPolicy(size_t frame_bytes) : frame_bytes_(frame_bytes) {}
  void act(const std::vector<Observation>& batch, std::vector<Action>& actions) override {
    actions.resize(batch.size());
    for (size_t i = 0; i < batch.size(); ++i) {
      if (!batch[i].frame) throw std::runtime_error("no frame");
      uint32_t h = 2166136261u;
      for (size_t b = 0; b < frame_bytes_; b += 97) h = (h ^ batch[i].frame[b]) * 16777619u;
      actions[i] = static_cast<Action>(h % 3);
    }
  }
  std::string name() const override { return "frame-hash"; }

 private:
  size_t frame_bytes_;
};

class AlwaysRight final : public Policy {
 public:
  void act(const std::vector<Observation>& batch, std::vector<Action>& actions) override {
    actions.assign(batch.size(), Action::TurnRight);
  }
  bool needs_frames() const override { return false; }
  std::string name() const override { return "always-right"; }
};

class Throwing final : public Policy {
 public:
  void act(const std::vector<Observation>&, std::vector<Action>&) override { throw std::runtime_error("boom"); }
  bool needs_frames() const override { return false; }
  std::string name() const override { return "throwing"; }
};

void expect_same_traces(const std::vector<EpisodeTrace>& a, const std::vector<EpisodeTrace>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].episode.seed, b[i].episode.seed) << what;
    ASSERT_EQ(a[i].final_state.outcome, b[i].final_state.outcome) << what << " episode " << i;
    ASSERT_EQ(a[i].final_state.steps, b[i].final_state.steps) << what << " episode " << i;
    ASSERT_EQ(a[i].steps.size(), b[i].steps.size()) << what;
    for (size_t s = 0; s < a[i].steps.size(); ++s) {
      ASSERT_EQ(a[i].steps[s].action, b[i].steps[s].action) << what << " episode " << i << " step " << s;
      ASSERT_EQ(a[i].steps[s].label, b[i].steps[s].label) << what;
      ASSERT_EQ(a[i].steps[s].actor, b[i].steps[s].actor) << what;
      ASSERT_EQ(a[i].steps[s].pose.x, b[i].steps[s].pose.x) << what;
      ASSERT_EQ(a[i].steps[s].pose.heading, b[i].steps[s].pose.heading) << what;
    }
    ASSERT_EQ(a[i].frame_bytes, b[i].frame_bytes);
    if (a[i].frame_bytes) {
      ASSERT_EQ(0, std::memcmp(a[i].frames.get(), b[i].frames.get(), a[i].steps.size() * a[i].frame_bytes))
          << what << " frames of episode " << i;
    }
    ASSERT_EQ(a[i].compressed.size(), b[i].compressed.size());
    for (size_t s = 0; s < a[i].compressed.size(); ++s) ASSERT_EQ(a[i].compressed[s].bytes, b[i].compressed[s].bytes);
  }
}

TEST(Rollout, SameResultsInEpisodeOrderForAnyThreadsAndBatches) {
  const EnvConfig config;
  Oracle oracle(config);
  const RolloutPolicies policies{&oracle, &oracle, {}};
  std::vector<std::vector<EpisodeTrace>> runs;
  std::vector<std::vector<EpisodeResult>> results;
  for (auto [threads, batch, parallelism] :
       {std::tuple{1, 64, RolloutParallelism::Batches}, std::tuple{2, 7, RolloutParallelism::Batches},
        std::tuple{3, 1, RolloutParallelism::Batches}, std::tuple{2, 33, RolloutParallelism::InsidePolicy}}) {
    RolloutOptions o;
    o.threads = threads;
    o.batch_size = batch;
    o.parallelism = parallelism;
    o.record_steps = true;
    CollectingSink sink;
    results.push_back(run_rollouts(config, 300, hard_episodes(config, 4), policies, o, &sink));
    runs.push_back(std::move(sink.traces));
  }
  for (size_t r = 1; r < runs.size(); ++r) {
    expect_same_traces(runs[0], runs[r], "threads/batch/parallelism");
    for (size_t i = 0; i < results[0].size(); ++i) {
      EXPECT_EQ(results[0][i].outcome, results[r][i].outcome);
      EXPECT_EQ(results[0][i].length, results[r][i].length);
    }
  }
  // The traces are what the world does: replaying the actions gives the same ending.
  for (const EpisodeTrace& t : runs[0]) {
    AgentState s = initial_state(t.episode);
    for (const StepTrace& st : t.steps) {
      EXPECT_EQ(st.pose.x, s.pose.x);
      EXPECT_EQ(st.label, st.action);  // the oracle acts and labels
      EXPECT_EQ(st.actor, dataset::Actor::Oracle);
      step(config, t.episode, s, st.action);
    }
    EXPECT_EQ(s.outcome, t.final_state.outcome);
    EXPECT_TRUE(s.done());
  }
}

TEST(Rollout, FramesReachPoliciesThatReadThemAndTheSink) {
  EnvConfig config;
  config.width = 64;
  config.height = 36;
  const Renderer renderer(config);
  Oracle oracle(config);
  FrameHashPolicy learner(renderer.frame_bytes());
  std::vector<std::vector<EpisodeTrace>> runs;
  for (auto [threads, parallelism, compress] :
       {std::tuple{1, RolloutParallelism::Batches, false}, std::tuple{2, RolloutParallelism::Batches, false},
        std::tuple{2, RolloutParallelism::InsidePolicy, false}, std::tuple{2, RolloutParallelism::Batches, true}}) {
    RolloutOptions o;
    o.threads = threads;
    o.batch_size = 8;
    o.parallelism = parallelism;
    o.record_frames = true;
    o.compress_frames = compress;
    CollectingSink sink;
    run_rollouts(config, 40, hard_episodes(config, 8), {&learner, &oracle, {}}, o, &sink);
    runs.push_back(std::move(sink.traces));
  }
  expect_same_traces(runs[0], runs[1], "threads");
  expect_same_traces(runs[0], runs[2], "parallelism");
  std::vector<uint8_t> expected(renderer.frame_bytes()), decoded(renderer.frame_bytes());
  for (size_t i = 0; i < runs[0].size(); ++i) {
    const EpisodeTrace& t = runs[0][i];
    ASSERT_EQ(t.frame_bytes, renderer.frame_bytes());
    ASSERT_EQ(runs[3][i].compressed.size(), t.steps.size());
    for (size_t s = 0; s < t.steps.size(); ++s) {
      renderer.render(t.episode, t.steps[s].pose, expected.data());
      ASSERT_EQ(0, std::memcmp(expected.data(), t.frame(s), expected.size())) << "episode " << i << " step " << s;
      const auto& c = runs[3][i].compressed[s];
      ASSERT_TRUE(dataset::decompress_frame(c.bytes.data(), c.bytes.size(), c.raw, decoded.data(), decoded.size()));
      ASSERT_EQ(decoded, expected) << "compressed frame, episode " << i << " step " << s;
      // The learner acted, the oracle labelled.
      EXPECT_EQ(t.steps[s].actor, dataset::Actor::Learner);
      AgentState state;
      state.pose = t.steps[s].pose;
      state.steps = static_cast<int>(s);
      EXPECT_EQ(t.steps[s].label, oracle.action(t.episode, state));
    }
  }
}

TEST(Rollout, RejectsBadOptionsAndPassesOnAPolicyFailure) {
  const EnvConfig config;
  Oracle oracle(config);
  Throwing throwing;
  RolloutOptions o;
  o.threads = 2;
  EXPECT_THROW(run_rollouts(config, 10, hard_episodes(config, 0), {&throwing, nullptr, {}}, o), std::runtime_error);
  o.batch_size = 0;
  EXPECT_THROW(run_rollouts(config, 10, hard_episodes(config, 0), {&oracle, &oracle, {}}, o), std::invalid_argument);
  EXPECT_THROW(run_rollouts(config, 10, hard_episodes(config, 0), {nullptr, &oracle, {}}, RolloutOptions{}),
               std::invalid_argument);
  EXPECT_TRUE(run_rollouts(config, 0, hard_episodes(config, 0), {&oracle, &oracle, {}}).empty());
}

TEST(Mixture, CoinIsDeterministicWithTheShareBeta) {
  const EnvConfig config;
  Oracle oracle(config);
  AlwaysRight learner;
  for (double beta : {0.0, 0.25, 0.5, 1.0}) {
    MixturePolicy mixture(oracle, &learner, beta);
    int oracle_steps = 0, total = 0;
    for (int i = 0; i < 2000; ++i) {
      const Episode e = make_episode(config, Mode::Easy, Split::Train, episode_seed(SeedStream::Train, 1, i));
      for (int s = 0; s < 10; ++s) {
        const bool a = mixture.oracle_acts(e, s);
        ASSERT_EQ(a, MixturePolicy(oracle, &learner, beta).oracle_acts(e, s));
        oracle_steps += a;
        ++total;
      }
    }
    EXPECT_NEAR(oracle_steps / double(total), beta, 0.015) << "beta " << beta;
  }
  EXPECT_THROW(MixturePolicy(oracle, nullptr, 0.5), std::invalid_argument);
  EXPECT_THROW(MixturePolicy(oracle, &learner, 1.5), std::invalid_argument);
  EXPECT_NO_THROW(MixturePolicy(oracle, nullptr, 1.0));
}

TEST(Mixture, RolloutsRecordWhoActedAndTheOracleLabelsEveryState) {
  const EnvConfig config;
  Oracle oracle(config);
  AlwaysRight learner;
  MixturePolicy mixture(oracle, &learner, 0.5);
  RolloutPolicies policies{&mixture, &oracle, [&](const Episode& e, int s) { return mixture.actor(e, s); }};
  RolloutOptions o;
  o.record_steps = true;
  o.threads = 2;
  CollectingSink sink;
  run_rollouts(config, 200, hard_episodes(config, 3), policies, o, &sink);
  int learner_steps = 0, oracle_steps = 0;
  for (const EpisodeTrace& t : sink.traces) {
    for (size_t s = 0; s < t.steps.size(); ++s) {
      const StepTrace& st = t.steps[s];
      AgentState state;
      state.pose = st.pose;
      state.steps = static_cast<int>(s);
      EXPECT_EQ(st.label, oracle.action(t.episode, state));
      if (st.actor == dataset::Actor::Learner) {
        EXPECT_EQ(st.action, Action::TurnRight);
        EXPECT_FALSE(mixture.oracle_acts(t.episode, static_cast<int>(s)));
        ++learner_steps;
      } else {
        EXPECT_EQ(st.action, st.label);
        EXPECT_TRUE(mixture.oracle_acts(t.episode, static_cast<int>(s)));
        ++oracle_steps;
      }
    }
  }
  EXPECT_GT(learner_steps, 100);
  EXPECT_GT(oracle_steps, 100);
}

}  // namespace
}  // namespace raygate
