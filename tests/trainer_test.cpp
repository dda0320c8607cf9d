// The trainer: minibatches, the validation split and shuffles, training, resume and warm
// starts, and the checkpoints it writes.
#include "tests/trainer_fixture.hpp"

namespace raygate::train {
namespace {

// ---- minibatches -------------------------------------------------------------------------

TEST_F(TrainerTest, BatchesCarryFramesLabelsAndTokensOfEachState) {
  const std::string d = dataset("d", 2, 3, 5);
  TrainingData data({d});
  ASSERT_EQ(data.shards().size(), 2u);
  EXPECT_EQ(data.num_states(), 30u);
  EXPECT_EQ(data.height(), kH);
  std::vector<StateRef> order = shuffled(data.all_states(), 7, 0);
  BatchPlan plan;
  plan.states = order;
  plan.batch_size = 4;
  BatchStream stream(data, std::move(plan));
  EXPECT_EQ(stream.num_batches(), 8u);  // 30 / 4, the last one smaller
  Batch b;
  size_t seen = 0, starts = 0;
  std::vector<uint8_t> frame(static_cast<size_t>(kH) * kW * 3);
  while (stream.next(b)) {
    ASSERT_EQ(b.images.size(), static_cast<size_t>(b.size) * kH * kW * 3);
    for (int i = 0; i < b.size; ++i) {
      const StateRef ref = order[seen + i];
      EXPECT_EQ(b.states[i], ref);
      data.shards()[ref.shard].read_frame(ref.row, frame.data());
      // HWC floats / 255, as the network reads them.
      for (size_t k = 0; k < frame.size(); k += 997)
        ASSERT_FLOAT_EQ(b.images[i * frame.size() + k], frame[k] / 255.0f);
      EXPECT_EQ(b.labels[i], data.step(ref).oracle_action);
      EXPECT_EQ(b.tokens[i], data.episode(ref).tokens);
      starts += data.step(ref).step == 0;
    }
    seen += b.size;
  }
  EXPECT_EQ(seen, 30u);
  EXPECT_EQ(starts, 6u);  // 2 shards x 3 episodes
  EXPECT_FALSE(stream.next(b));
}

TEST_F(TrainerTest, FrameToChwIsPyTorchsLayout) {
  const uint8_t hwc[2 * 3 * 3] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17};  // 2x3 RGB
  float chw[18];
  frame_to_chw(hwc, 2, 3, chw);
  EXPECT_FLOAT_EQ(chw[0], 0 / 255.0f);       // R(0,0)
  EXPECT_FLOAT_EQ(chw[1], 3 / 255.0f);       // R(0,1)
  EXPECT_FLOAT_EQ(chw[6], 1 / 255.0f);       // G(0,0)
  EXPECT_FLOAT_EQ(chw[12 + 5], 17 / 255.0f);  // B(1,2)
}

TEST_F(TrainerTest, ValidationSplitIsByEpisodeAndDeterministic) {
  const std::string d = dataset("d", 2, 10, 4);
  TrainingData data({d});
  const DataSplit a = split_by_episode(data, 0.25, 5);
  const DataSplit b = split_by_episode(data, 0.25, 5);
  EXPECT_EQ(a.train, b.train);
  EXPECT_EQ(a.validation, b.validation);
  EXPECT_EQ(a.train.size() + a.validation.size(), data.num_states());
  EXPECT_EQ(a.validation.size(), 5u * 4u);  // round(0.25 * 20 episodes) = 5 episodes
  std::set<std::pair<uint32_t, uint32_t>> val_episodes;
  for (const StateRef& r : a.validation) val_episodes.insert({r.shard, data.step(r).episode});
  for (const StateRef& r : a.train) EXPECT_EQ(val_episodes.count({r.shard, data.step(r).episode}), 0u);
  EXPECT_NE(split_by_episode(data, 0.25, 6).validation, a.validation);
  EXPECT_TRUE(split_by_episode(data, 0, 5).validation.empty());
}

TEST_F(TrainerTest, ShuffleDependsOnSeedAndEpochOnly) {
  std::vector<StateRef> states;
  for (uint32_t i = 0; i < 50; ++i) states.push_back({0, i});
  EXPECT_EQ(shuffled(states, 1, 3), shuffled(states, 1, 3));
  EXPECT_NE(shuffled(states, 1, 3), shuffled(states, 1, 4));
  EXPECT_NE(shuffled(states, 2, 3), shuffled(states, 1, 3));
  auto s = shuffled(states, 1, 3);
  std::sort(s.begin(), s.end(), [](StateRef a, StateRef b) { return a.row < b.row; });
  EXPECT_EQ(s, states);  // a permutation
}

// ---- training ----------------------------------------------------------------------------

TEST_F(TrainerTest, LossGoesDownAndValidationAccuracyRises) {
  const std::string d = dataset("d", 1, 10, 8);
  for (ModelKind kind : {ModelKind::gated_attention, ModelKind::concat}) {
    TrainOptions o = options(d, path("c.h5"));
    o.model = kind;
    o.config.epochs = 4;
    const TrainResult r = train(o);
    ASSERT_EQ(r.epochs.size(), 4u);
    EXPECT_LT(r.epochs.back().train_loss, 0.5 * r.epochs.front().train_loss) << model_kind_name(kind);
    EXPECT_GE(r.epochs.back().val_accuracy, 0.9) << model_kind_name(kind);
    EXPECT_EQ(r.validation_episodes, 2u);
    EXPECT_EQ(r.train_states + r.validation_states, 80u);
    const Checkpoint c = load_checkpoint(path("c.h5"));
    EXPECT_EQ(c.epoch, 4);
    EXPECT_EQ(c.model_kind, model_kind_name(kind));
  }
}

TEST_F(TrainerTest, SameSeedAndThreadsGiveTheSameWeights) {
  const std::string d = dataset("d");
  TrainOptions o = options(d, path("a.h5"));
  o.threads = 2;
  train(o);
  o.out = path("b.h5");
  o.prefetch = false;  // reading on the training thread changes nothing
  train(o);
  expect_same_tensors(load_checkpoint(path("a.h5")), load_checkpoint(path("b.h5")));
  o.out = path("c.h5");
  o.seed = 4;
  train(o);
  EXPECT_NE(load_checkpoint(path("a.h5")).parameters[0].values, load_checkpoint(path("c.h5")).parameters[0].values);
}

TEST_F(TrainerTest, ResumeEqualsAnUninterruptedRun) {
  const std::string d = dataset("d");
  TrainOptions o = options(d, path("whole.h5"));
  o.threads = 2;
  o.config.epochs = 3;
  const TrainResult whole = train(o);
  // The same run stopped after 1 epoch, then resumed twice (1 -> 2 -> 3).
  o.out = path("part.h5");
  o.config.epochs = 1;
  train(o);
  o.resume = path("part.h5");
  o.config.epochs = 2;
  train(o);
  o.config.epochs = 3;
  const TrainResult resumed = train(o);
  expect_same_tensors(load_checkpoint(path("whole.h5")), load_checkpoint(path("part.h5")));
  ASSERT_EQ(resumed.epochs.size(), 3u);
  for (int e = 0; e < 3; ++e) {
    EXPECT_EQ(resumed.epochs[e].train_loss, whole.epochs[e].train_loss);
    EXPECT_EQ(resumed.epochs[e].val_accuracy, whole.epochs[e].val_accuracy);
  }
  // Resuming needs the same run: another seed or model is refused, naming the file.
  o.seed = 99;
  EXPECT_EQ(error_of([&] { train(o); }),
            path("part.h5") + ": cannot resume with --seed 99: the checkpoint was trained with --seed 3");
  o.seed = 3;
  o.model = ModelKind::concat;
  EXPECT_EQ(error_of([&] { train(o); }), path("part.h5") + ": checkpoint is a ga model, expected concat");
  o.model = ModelKind::gated_attention;
  o.data = {dataset("other", 2)};
  EXPECT_TRUE(contains(error_of([&] { train(o); }), "cannot resume on other data")) << error_of([&] { train(o); });
}

// A checkpoint of the code before the record schema (tests/fixtures/v1-run's round 1: one
// epoch, a version-1 train_config naming the settings since removed at their neutral values)
// resumes: its settings read as today's defaults, and its second epoch reaches what an
// uninterrupted two-epoch run of this code reaches. Bit for bit where the fixture's kernel is
// this machine's (an AVX-512 build on Eigen, one thread); elsewhere float rounding apart.
TEST_F(TrainerTest, ACheckpointOfTheEarlierSchemaResumes) {
  fs::copy(fs::path(RAYGATE_SOURCE_DIR) / "tests/fixtures/v1-run", dir_ / "run", fs::copy_options::recursive);
  const std::string earlier = path("run/round-1.h5");
  const TrainOptions then = TrainOptions::from_json(load_checkpoint_header(earlier).train_config_json);
  TrainConfig expected;
  expected.epochs = 1;
  EXPECT_EQ(then.config, expected) << then.config.to_json().dump();
  EXPECT_EQ(then.seed, 3u);
  TrainOptions o;
  o.data = {path("run/data")};
  o.resume = earlier;
  o.out = path("resumed.h5");
  o.config = then.config;
  o.config.epochs = 2;
  o.seed = then.seed;
  o.threads = 1;
  o.progress = false;
  EXPECT_EQ(train(o).epochs_done, 2);
  TrainOptions whole = o;
  whole.resume.clear();
  whole.out = path("whole.h5");
  train(whole);
  const Checkpoint a = load_checkpoint(o.out), b = load_checkpoint(whole.out);
  ASSERT_EQ(a.parameters.size(), b.parameters.size());
  double worst = 0;
  for (size_t i = 0; i < a.parameters.size(); ++i)
    for (size_t k = 0; k < a.parameters[i].values.size(); ++k)
      worst = std::max(worst, std::fabs(double(a.parameters[i].values[k]) - b.parameters[i].values[k]));
  const nlohmann::json trained = nlohmann::json::parse(load_checkpoint_header(earlier).trainer_state_json);
  // The fixture was made by an optimised AVX-512 build; an instrumented -O1 build rounds
  // its epoch differently even on the same GEMM kernel.
#if defined(__AVX512F__) && !defined(__SANITIZE_ADDRESS__)
  const bool same_build = trained.at("gemm") == nn::gemm_backend_name(nn::gemm_backend());
#else
  const bool same_build = false;
#endif
  if (same_build) {
    EXPECT_EQ(worst, 0.0) << "the fixture's kernel: the same bits";
  }
  EXPECT_LT(worst, 1e-3) << "float rounding apart, the same run";
}

TEST_F(TrainerTest, ZeroEpochsWritesTheInitialisedCheckpoint) {
  const std::string d = dataset("d");
  TrainOptions o = options(d, path("zero.h5"));
  o.config.epochs = 0;
  const TrainResult r = train(o);
  EXPECT_TRUE(r.epochs.empty());
  const Checkpoint c = load_checkpoint(path("zero.h5"));
  EXPECT_EQ(c.epoch, 0);
  // The same weights as the first checkpoint of a real run with that seed...
  o.config.epochs = 1;
  o.out = path("one.h5");
  int calls = 0;
  Checkpoint before;
  o.on_batch = [&](int, size_t, double, Model& m) {
    if (calls++ == 0) before = make_checkpoint(m);
  };
  train(o);
  for (size_t i = 0; i < c.parameters.size(); ++i) EXPECT_EQ(c.parameters[i].values, before.parameters[i].values);
  // ... whose optimiser state starts at zero.
  for (const auto& t : c.optimizer.at("square_avg"))
    for (float v : t.values) ASSERT_EQ(v, 0.0f);
}

TEST_F(TrainerTest, ABatchLargerThanTheDataTakesAllOfIt) {
  const std::string d = dataset("d", 1, 3, 4);
  TrainOptions o = options(d, path("c.h5"));
  o.config.val_fraction = 0;
  o.config.batch = 1000;
  o.config.epochs = 2;
  std::vector<size_t> batches;
  o.on_batch = [&](int, size_t b, double, Model& m) {
    batches.push_back(b);
    EXPECT_EQ(m.batch(), 12);
  };
  const TrainResult r = train(o);
  EXPECT_EQ(batches, (std::vector<size_t>{0, 0}));  // one batch per epoch
  EXPECT_TRUE(std::isnan(r.epochs.back().val_accuracy));
  EXPECT_TRUE(contains(load_checkpoint(path("c.h5")).optimizer_json, "\"step\":2"));
}

TEST_F(TrainerTest, ANaNLossStopsAndKeepsTheLastGoodCheckpoint) {
  const std::string d = dataset("d");
  TrainOptions o = options(d, path("c.h5"));
  o.config.epochs = 3;
  o.on_batch = [](int epoch, size_t batch, double, Model& m) {
    if (epoch == 2 && batch == 1) m.parameter("policy.bias").value[0] = std::numeric_limits<float>::quiet_NaN();
  };
  const std::string msg = error_of([&] { train(o); });
  EXPECT_TRUE(contains(msg, "loss is NaN at epoch 2, batch 3")) << msg;
  EXPECT_TRUE(contains(msg, path("c.h5") + " keeps the checkpoint of epoch 1")) << msg;
  const Checkpoint c = load_checkpoint(path("c.h5"));
  EXPECT_EQ(c.epoch, 1);
  for (const auto& t : c.parameters)
    for (float v : t.values) ASSERT_TRUE(std::isfinite(v)) << t.name;
  for (const auto& e : fs::directory_iterator(dir_)) EXPECT_FALSE(contains(e.path().string(), ".tmp-"));
}

TEST_F(TrainerTest, AHugeLearningRateDivergesWithAClearError) {
  const std::string d = dataset("d");
  TrainOptions o = options(d, path("c.h5"));
  o.config.lr = 1e6;  // the largest rate accepted
  o.config.epochs = 3;
  const std::string msg = error_of([&] { train(o); });
  EXPECT_TRUE(contains(msg, "training diverged")) << msg;
  EXPECT_TRUE(std::isfinite(load_checkpoint(path("c.h5")).parameters[0].values[0]));
}

TEST_F(TrainerTest, BadOptionsAreOneLineErrors) {
  const std::string d = dataset("d");
  TrainOptions o = options(d, path("c.h5"));
  o.config.lr = std::nan("");
  EXPECT_EQ(error_of([&] { train(o); }), "lr must be in (0, 1000000], got nan");
  o = options(d, path("c.h5"));
  o.config.val_fraction = 1;
  EXPECT_EQ(error_of([&] { train(o); }), "val_fraction must be in [0, 1), got 1");
  o = options(path("nowhere"), path("c.h5"));
  EXPECT_TRUE(contains(error_of([&] { train(o); }), path("nowhere"))) << error_of([&] { train(o); });
}

TEST_F(TrainerTest, WarmStartBeginsFromTheCheckpointsWeights) {
  const std::string d = dataset("d");
  TrainOptions o = options(d, path("round1.h5"));
  train(o);
  const Checkpoint round1 = load_checkpoint(path("round1.h5"));
  TrainOptions w = options(d, path("round2.h5"));
  w.warm_start = path("round1.h5");
  w.config.epochs = 0;
  train(w);
  const Checkpoint start = load_checkpoint(path("round2.h5"));
  EXPECT_EQ(start.epoch, 0);
  expect_same_tensors(round1, start);
  w.data = {dataset("bigger", 2, 6, 6, kH, kW, 50)};  // a later round sees more data
  w.config.epochs = 1;
  EXPECT_NO_THROW(train(w));
}

// ---- checkpoints of real models ------------------------------------------------------------

TEST_F(TrainerTest, CheckpointNamesAndShapesAreTorchsStateDict) {
  const size_t V = Catalog::standard().vocabulary().size();
  for (ModelKind kind : {ModelKind::gated_attention, ModelKind::concat}) {
    ModelConfig mc;
    mc.kind = kind;  // the paper's 168x300
    Model model(mc, 1);
    const std::string file = path("paper.h5");
    save_checkpoint(file, make_checkpoint(model));
    h5::File f = h5::File::open_read(file);
    std::vector<std::pair<std::string, std::vector<uint64_t>>> expected = {
        {"conv1.weight", {128, 3, 8, 8}}, {"conv1.bias", {128}},  {"conv2.weight", {64, 128, 4, 4}},
        {"conv2.bias", {64}},             {"conv3.weight", {64, 64, 4, 4}}, {"conv3.bias", {64}},
        {"embedding.weight", {V, 32}},    {"gru.weight_ih_l0", {768, 32}}, {"gru.weight_hh_l0", {768, 256}},
        {"gru.bias_ih_l0", {768}},        {"gru.bias_hh_l0", {768}}};
    if (kind == ModelKind::gated_attention) {
      expected.push_back({"attention.weight", {64, 256}});
      expected.push_back({"attention.bias", {64}});
      expected.push_back({"fc.weight", {512, 8704}});
    } else {
      expected.push_back({"fc.weight", {512, 8960}});
    }
    expected.push_back({"fc.bias", {512}});
    expected.push_back({"policy.weight", {3, 512}});
    expected.push_back({"policy.bias", {3}});
    std::vector<std::string> names;
    for (const auto& [name, shape] : expected) {
      EXPECT_EQ(f.shape_of(name), shape) << name;
      names.push_back(name);
    }
    std::sort(names.begin(), names.end());
    EXPECT_EQ(f.dataset_names("/"), names) << "no other tensor at the root";
    EXPECT_EQ(f.read_string_attr(f.id(), "model_kind"), model_kind_name(kind));
    EXPECT_EQ(f.read_int_attr(f.id(), "image_height"), 168);
    EXPECT_EQ(f.read_int_attr(f.id(), "image_width"), 300);
    // And it loads back into a model, value for value.
    Model again(mc, 2);
    load_parameters(file, load_checkpoint(file), again);
    for (size_t i = 0; i < model.parameters().size(); ++i)
      EXPECT_EQ(again.parameters()[i]->value, model.parameters()[i]->value);
  }
}

TEST_F(TrainerTest, TrainingCheckpointsHoldOptimizerStateUnderTheSameNames) {
  const std::string d = dataset("d");
  TrainOptions o = options(d, path("c.h5"));
  o.config.epochs = 1;
  train(o);
  h5::File f = h5::File::open_read(path("c.h5"));
  EXPECT_EQ(f.group_names("optimizer"), (std::vector<std::string>{"square_avg"}));
  for (const std::string kind : {"square_avg"}) {
    EXPECT_EQ(f.shape_of("optimizer/" + kind + "/conv1.weight"), f.shape_of("conv1.weight"));
    EXPECT_EQ(f.shape_of("optimizer/" + kind + "/policy.bias"), f.shape_of("policy.bias"));
  }
  EXPECT_EQ(f.read_int_attr(f.id(), "epoch"), 1);
  EXPECT_EQ(f.read_int_attr(f.id(), "format_version"), kCheckpointFormatVersion);
  const std::string vocab = f.read_string_attr(f.id(), "vocabulary");
  EXPECT_TRUE(contains(vocab, "\"Go\"") || contains(vocab, "\"go\"")) << vocab;
  EXPECT_TRUE(contains(f.read_string_attr(f.id(), "train_config"), "\"lr\""));
}

TEST_F(TrainerTest, WrongModelOrImageSizeIsAClearError) {
  const std::string d = dataset("d");
  TrainOptions o = options(d, path("ga.h5"));
  o.config.epochs = 0;
  train(o);
  ModelConfig mc;
  mc.kind = ModelKind::concat;
  mc.height = kH;
  mc.width = kW;
  Model concat(mc);
  EXPECT_EQ(error_of([&] { load_parameters(path("ga.h5"), load_checkpoint(path("ga.h5")), concat); }),
            path("ga.h5") + ": checkpoint is a ga model, expected concat");
  // Predict on data of another size.
  const std::string big = dataset("big", 1, 2, 3, 56, 80);
  PredictOptions p{path("ga.h5"), {big}, path("p.h5"), 16, 1, false};
  EXPECT_EQ(error_of([&] { predict(p); }), path("ga.h5") + ": checkpoint image size 48x64, data is 56x80");
  EXPECT_FALSE(fs::exists(path("p.h5")));
  // Warm start from a checkpoint of another size.
  TrainOptions w = options(big, path("w.h5"));
  w.warm_start = path("ga.h5");
  EXPECT_EQ(error_of([&] { train(w); }), path("ga.h5") + ": checkpoint image size 48x64, data is 56x80");
}

}  // namespace
}  // namespace raygate::train
