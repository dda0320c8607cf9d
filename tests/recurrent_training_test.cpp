// The recurrent network (ga-lstm) in the trainer and in rollouts: whole-episode batches,
// training, resume and checkpoints, the settings it refuses, its memory through act() and
// through a DAgger mixture, and predict.
#include <map>

#include "eval/attention.hpp"
#include "generator/mixture_policy.hpp"
#include "tests/trainer_fixture.hpp"
#include "train/episode_batches.hpp"

namespace raygate::train {
namespace {

TrainOptions recurrent_options(const TrainOptions& base) {
  TrainOptions o = base;
  o.model = ModelKind::ga_lstm;
  o.config = o.config.whole_episodes();
  return o;
}

TEST_F(TrainerTest, EpisodeBatchesKeepWholeEpisodesInStepOrder) {
  const std::string d = dataset("d", 2, 5, 4);
  TrainingData data({d});
  const auto episodes = episodes_of(data, data.all_states());
  ASSERT_EQ(episodes.size(), 10u);
  BatchPlan plan = episode_plan(episodes, 6, true, true, 3, 1);
  EXPECT_EQ(plan.batch_ends.size(), 5u);  // 4 + 4 states reach 6: two episodes a batch
  EXPECT_EQ(plan.states.size(), 40u);
  EXPECT_NE(plan.states, data.all_states());  // shuffled by episode
  BatchStream stream(data, std::move(plan));
  Batch b;
  std::set<std::pair<uint32_t, uint32_t>> seen;
  int mirrored_turns = 0;
  while (stream.next(b)) {
    ASSERT_EQ(b.lengths, (std::vector<int>{4, 4}));
    for (int e = 0; e < 2; ++e) {
      const StateRef first = b.states[e * 4];
      EXPECT_EQ(data.step(first).step, 0u);
      for (int t = 0; t < 4; ++t) {
        const StateRef s = b.states[e * 4 + t];
        EXPECT_EQ(s.shard, first.shard);
        EXPECT_EQ(s.row, first.row + t);  // step order
        EXPECT_EQ(b.tokens[e * 4 + t], b.tokens[e * 4]);
        seen.insert({s.shard, s.row});
        const int recorded = data.step(s).oracle_action;
        if (recorded != 2) mirrored_turns += b.labels[e * 4 + t] != recorded;
      }
    }
  }
  EXPECT_EQ(seen.size(), 40u);  // every state once
  EXPECT_GT(mirrored_turns, 0);
}

TEST_F(TrainerTest, EpisodeBatchesSplitOverPartsByEpisode) {
  const std::string d = dataset("d", 1, 5, 3);
  TrainingData data({d});
  const auto episodes = episodes_of(data, data.all_states());
  std::vector<int> lengths[2];
  for (int part = 0; part < 2; ++part) {
    BatchPlan plan = episode_plan(episodes, 9, false, false, 1, 0);  // 3 episodes, then 2
    plan.part = part;
    plan.parts = 2;
    BatchStream stream(data, std::move(plan));
    Batch b;
    while (stream.next(b)) {
      EXPECT_EQ(b.whole_size, b.whole_frames);
      for (int n : b.lengths) lengths[part].push_back(n);
      EXPECT_EQ(b.size, 3 * static_cast<int>(b.lengths.size()));
    }
  }
  EXPECT_EQ(lengths[0].size() + lengths[1].size(), 5u);
  EXPECT_EQ(lengths[0].size(), 3u);  // 2 of the first batch's 3 and 1 of the second's 2
}

TEST_F(TrainerTest, RecurrentTrainingWritesAGaLstmCheckpointAndResumesExactly) {
  const std::string d = dataset("d", 1, 8, 5);
  TrainOptions o = recurrent_options(options(d, path("full.h5")));
  o.config.epochs = 2;
  const TrainResult full = train(o);
  ASSERT_EQ(full.epochs.size(), 2u);
  for (const auto& e : full.epochs) {
    EXPECT_TRUE(std::isfinite(e.train_loss));
    EXPECT_TRUE(std::isfinite(e.val_loss));
  }
  const Checkpoint c = load_checkpoint(path("full.h5"));
  EXPECT_EQ(c.model_kind, "ga-lstm");
  ASSERT_NE(c.find("lstm.weight_hh"), nullptr);
  EXPECT_EQ(c.find("lstm.weight_hh")->shape, (std::vector<uint64_t>{1024, 256}));
  EXPECT_NE(c.find("time_emb_layer.weight"), nullptr);
  EXPECT_EQ(c.find("fc.weight"), nullptr);
  const auto model = load_recurrent_model(path("full.h5"));
  EXPECT_EQ(model->config().height, kH);

  TrainOptions first = o;
  first.out = path("half.h5");
  first.config.epochs = 1;
  train(first);
  TrainOptions rest = o;
  rest.out = path("half.h5");
  rest.resume = path("half.h5");
  train(rest);
  expect_same_tensors(load_checkpoint(path("half.h5")), c);
}

TEST_F(TrainerTest, RecurrentTrainingLowersTheLossOnItsData) {
  const std::string d = dataset("d", 1, 6, 6);
  TrainOptions o = recurrent_options(options(d, path("c.h5")));
  o.config.val_fraction = 0;
  o.config.epochs = 6;
  o.config.lr = 1e-3;
  const TrainResult r = train(o);
  EXPECT_LT(r.epochs.back().train_loss, 0.8 * r.epochs.front().train_loss);
}

TEST_F(TrainerTest, RecurrentTrainingRefusesPerStateSettingsByName) {
  const std::string d = dataset("d", 1, 4, 4);
  TrainOptions o = options(d, path("c.h5"));
  o.model = ModelKind::ga_lstm;
  o.config = TrainConfig();  // 4 instructions per frame, repeats dropped
  const std::string msg = error_of([&] { train(o); });
  EXPECT_TRUE(contains(msg, "frame_instructions must be 1")) << msg;
  EXPECT_TRUE(contains(msg, "whole episodes")) << msg;
  o.config.frame_instructions = 1;
  EXPECT_TRUE(contains(error_of([&] { train(o); }), "drop_repeats must be off"));
  EXPECT_FALSE(fs::exists(path("c.h5")));
}

TEST_F(TrainerTest, AFeedForwardCheckpointDoesNotResumeAsGaLstm) {
  const std::string d = dataset("d", 1, 4, 4);
  TrainOptions ff = options(d, path("ga.h5"));
  ff.config.epochs = 0;
  train(ff);
  TrainOptions o = recurrent_options(options(d, path("r.h5")));
  o.warm_start = path("ga.h5");
  const std::string msg = error_of([&] { train(o); });
  EXPECT_TRUE(contains(msg, "checkpoint is a ga model, expected ga-lstm")) << msg;
}

// --encoder-from: the Gated-Attention encoder of a ga checkpoint, the recurrent head as a
// fresh network of the same seed draws it; then trained as usual.
TEST_F(TrainerTest, EncoderFromCopiesAGaNetworksEncoderAndDrawsTheRest) {
  const std::string d = dataset("d", 1, 4, 4);
  TrainOptions ff = options(d, path("ga.h5"));
  ff.seed = 7;  // weights other than the recurrent network's draw
  ff.config.epochs = 1;
  train(ff);
  TrainOptions fresh = recurrent_options(options(d, path("fresh.h5")));
  fresh.config.epochs = 0;
  train(fresh);
  TrainOptions grafted = fresh;
  grafted.out = path("grafted.h5");
  grafted.encoder_from = path("ga.h5");
  train(grafted);
  const Checkpoint ga = load_checkpoint(path("ga.h5")), f = load_checkpoint(path("fresh.h5")),
                   g = load_checkpoint(path("grafted.h5"));
  int encoder = 0;
  for (const NamedTensor& t : g.parameters) {
    const NamedTensor* from = ga.find(t.name);
    if (from) ++encoder;
    EXPECT_EQ(t.values, (from ? from : f.find(t.name))->values) << t.name;
  }
  EXPECT_EQ(encoder, 13) << "conv1-3, embedding, gru (4), attention: weights and biases";
  EXPECT_NE(g.find("conv1.weight")->values, f.find("conv1.weight")->values);
  EXPECT_NE(g.train_config_json.find("encoder_from"), std::string::npos);
  EXPECT_EQ(TrainOptions::from_json(g.train_config_json).encoder_from, path("ga.h5"));
  EXPECT_EQ(f.train_config_json.find("encoder_from"), std::string::npos) << "absent when not given";
  grafted.config.epochs = 1;
  const TrainResult r = train(grafted);
  EXPECT_TRUE(std::isfinite(r.epochs.back().train_loss));

  // Refused: for another model, beside --warm-start, from a checkpoint that is not ga.
  TrainOptions bad = ff;
  bad.out = path("bad.h5");
  bad.encoder_from = path("ga.h5");
  EXPECT_TRUE(contains(error_of([&] { train(bad); }), "--encoder-from is for --model ga-lstm"));
  bad = grafted;
  bad.out = path("bad.h5");
  bad.warm_start = path("fresh.h5");
  EXPECT_TRUE(contains(error_of([&] { train(bad); }), "--encoder-from or --warm-start"));
  bad.warm_start.clear();
  bad.encoder_from = path("fresh.h5");
  const std::string msg = error_of([&] { train(bad); });
  EXPECT_TRUE(contains(msg, "fresh.h5") && contains(msg, "expected ga")) << msg;
  EXPECT_FALSE(fs::exists(path("bad.h5")));
}

// ---- the recurrent policy ------------------------------------------------------------------

RecurrentConfig small_config() {
  RecurrentConfig c;
  c.height = kH;
  c.width = kW;
  c.vocabulary = static_cast<int>(model_vocabulary().size());
  return c;
}

// Frames of one made-up episode and the world's objects the policy reads.
struct Scene {
  explicit Scene(int steps) : frames(static_cast<size_t>(steps) * kH * kW * 3) {
    uint64_t x = 17;
    for (auto& v : frames) v = static_cast<uint8_t>(splitmix64(x) >> 56);
    episode.seed = 99;
    episode.instruction_id = 0;
  }
  const uint8_t* frame(int t) const { return frames.data() + static_cast<size_t>(t) * kH * kW * 3; }
  std::vector<uint8_t> frames;
  Episode episode;
};

TEST_F(TrainerTest, RecurrentPolicyCarriesItsMemoryLikeAWholeEpisodeForward) {
  const int steps = 5;
  Scene scene(steps);
  RecurrentModel whole(small_config(), 4);
  std::vector<float> floats(scene.frames.size());
  for (size_t i = 0; i < floats.size(); ++i) floats[i] = scene.frames[i] / 255.0f;
  const auto& tokens = Catalog::standard().instruction(0).tokens;
  whole.forward(floats.data(), {std::vector<int>(tokens.begin(), tokens.end())}, {steps}, FrameLayout::hwc);
  std::vector<Action> greedy;
  for (int t = 0; t < steps; ++t) greedy.push_back(static_cast<Action>(argmax(whole.probabilities() + 3 * t, 3)));

  LearnedPolicy policy(std::make_unique<RecurrentModel>(small_config(), 4), 1);
  EXPECT_TRUE(policy.has_memory());
  EXPECT_EQ(policy.name(), "learned-ga-lstm");
  AgentState state;
  std::vector<Action> actions;
  for (int t = 0; t < steps; ++t) {
    state.steps = t;
    policy.act({{&scene.episode, &state, scene.frame(t)}}, actions);
    EXPECT_EQ(actions.at(0), greedy[t]) << "step " << t;
  }
  // A step it did not see is refused, not guessed.
  state.steps = steps + 2;
  const std::string msg = error_of([&] { policy.act({{&scene.episode, &state, scene.frame(0)}}, actions); });
  EXPECT_TRUE(contains(msg, "must act on every step of an episode, in order")) << msg;
}

// A policy that counts what it is asked about.
class CountingOracle : public Policy {
 public:
  void act(const std::vector<Observation>& batch, std::vector<Action>& actions) override {
    actions.assign(batch.size(), Action::Forward);
    calls += batch.size();
  }
  bool needs_frames() const override { return false; }
  std::string name() const override { return "counting"; }
  size_t calls = 0;
};

TEST_F(TrainerTest, AMixtureShowsARecurrentLearnerEveryStep) {
  const int steps = 12;
  Scene scene(steps);
  CountingOracle oracle;
  LearnedPolicy learner(std::make_unique<RecurrentModel>(small_config(), 4), 1);
  MixturePolicy mixture(oracle, &learner, 0.5);
  EXPECT_TRUE(mixture.has_memory());
  AgentState state;
  std::vector<Action> actions;
  for (int t = 0; t < steps; ++t) {  // the learner would refuse a step after one it missed
    state.steps = t;
    ASSERT_NO_THROW(mixture.act({{&scene.episode, &state, scene.frame(t)}}, actions)) << "step " << t;
  }
  EXPECT_GT(oracle.calls, 0u);
  EXPECT_LT(oracle.calls, static_cast<size_t>(steps));
}

TEST_F(TrainerTest, PredictRunsTheRecurrentNetworkEpisodeByEpisode) {
  const std::string d = dataset("d", 1, 3, 4);
  TrainOptions o = recurrent_options(options(d, path("c.h5")));
  o.config.epochs = 1;
  train(o);
  PredictOptions p;
  p.checkpoint = path("c.h5");
  p.data = {d};
  p.out = path("p.h5");
  p.batch = 5;  // whole episodes of 4 states: two per batch
  p.progress = false;
  p.threads = 1;
  const PredictResult r = predict(p);
  EXPECT_EQ(r.states, 12u);
  EXPECT_EQ(r.model_kind, "ga-lstm");

  // The probabilities of one forward over each whole episode (to rounding: a batch of two
  // episodes runs other matrix shapes).
  TrainingData data({d});
  auto model = load_recurrent_model(path("c.h5"));
  h5::File f = h5::File::open_read(path("p.h5"));
  const std::vector<float> probabilities = f.read_float("probabilities");
  const std::vector<float> attention = f.read_float("attention");
  ASSERT_EQ(attention.size(), 12u * 64u);
  BatchPlan plan = episode_plan(episodes_of(data, data.all_states()), 1, false, false, 0, 0);
  BatchStream stream(data, std::move(plan));
  Batch b;
  size_t row = 0;
  while (stream.next(b)) {
    model->forward(b.images.data(), {b.tokens[0]}, b.lengths, b.layout);
    for (int t = 0; t < b.size; ++t, ++row) {
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(probabilities[row * 3 + a], model->probabilities()[t * 3 + a], 1e-6);
      EXPECT_NEAR(attention[row * 64 + 5], model->attention()[5], 1e-6);
    }
  }
  EXPECT_EQ(row, 12u);
}

// `raygate attention` reads a ga-lstm checkpoint's gates: per instruction, those its
// network gives that instruction's episodes (any frames), and a concat one is refused.
TEST_F(TrainerTest, AttentionReadsTheRecurrentNetworksGatesPerInstruction) {
  const std::string d = dataset("d", 1, 3, 4);
  TrainOptions o = recurrent_options(options(d, path("c.h5")));
  o.config.epochs = 1;
  train(o);
  const std::vector<eval::AttentionRow> rows = eval::attention_vectors(path("c.h5"));
  const auto& catalog = Catalog::standard().instructions();
  ASSERT_EQ(rows.size(), catalog.size());
  auto model = load_recurrent_model(path("c.h5"));
  TrainingData data({d});
  BatchPlan plan = episode_plan(episodes_of(data, data.all_states()), 1, false, false, 0, 0);
  BatchStream stream(data, std::move(plan));
  Batch b;
  ASSERT_TRUE(stream.next(b));
  float spread = 0;
  for (size_t i : {size_t(0), size_t(17), catalog.size() - 1}) {
    model->forward(b.images.data(), {catalog[i].tokens}, b.lengths, b.layout);
    EXPECT_EQ(rows[i].instruction_id, catalog[i].id);
    for (int k = 0; k < 64; ++k) EXPECT_NEAR(rows[i].values[k], model->attention()[k], 1e-6) << i << " " << k;
    for (int k = 0; k < 64; ++k) spread = std::max(spread, std::fabs(rows[i].values[k] - rows[0].values[k]));
  }
  EXPECT_GT(spread, 1e-4f) << "instructions get gates of their own";

  TrainOptions concat = options(d, path("concat.h5"));
  concat.model = ModelKind::concat;
  concat.config.epochs = 0;
  train(concat);
  const std::string msg = error_of([&] { eval::attention_vectors(path("concat.h5")); });
  EXPECT_TRUE(contains(msg, "is a concat model, expected ga or ga-lstm")) << msg;
}

}  // namespace
}  // namespace raygate::train
