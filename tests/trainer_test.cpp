// The trainer on tiny synthetic datasets (48x64 frames): minibatch streaming, the
// validation split, loss going down, determinism, exact resume, --epochs 0, batch > data,
// divergence, predict, the learned policy, and the command line end to end.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <sys/wait.h>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include "tests/requirement.hpp"
#include "tests/scratch_test.hpp"
#include "bench/train_memory_bench.hpp"
#include "dataset/hdf5_file.hpp"
#include "generator/catalog.hpp"
#include "generator/episode.hpp"
#include "train/batches.hpp"
#include "train/checkpoint.hpp"
#include "train/learned_policy.hpp"
#include "train/model_state.hpp"
#include "train/nn/gemm.hpp"
#include "train/predict.hpp"
#include "train/trainer.hpp"
#include "tests/earlier_settings.hpp"

namespace raygate::train {
namespace {

namespace fs = std::filesystem;
namespace h5 = dataset::h5;

constexpr int kH = 48, kW = 64;

class TrainerTest : public ScratchTest {
 protected:
  TrainerTest() : ScratchTest("trainer") {}

  // A dataset folder with `shards` shards of `episodes` x `steps` states.
  std::string dataset(const std::string& name, int shards = 1, int episodes = 6, int steps = 6, int h = kH,
                      int w = kW, uint64_t seed = 1) {
    const std::string d = path(name);
    for (int s = 0; s < shards; ++s) {
      bench::SyntheticDataOptions o{episodes, steps, h, w, seed + static_cast<uint64_t>(s) * 101};
      bench::write_synthetic_shard(d, "shard-" + std::to_string(s), o);
    }
    return d;
  }

  TrainOptions options(const std::string& data, const std::string& out) const {
    TrainOptions o;
    o.config = test::earlier_train_settings();
    o.data = {data};
    o.out = out;
    o.config.epochs = 2;
    o.config.batch = 8;
    // One thread: ctest runs suites side by side, and OpenMP's spinning workers slow to a
    // crawl on an oversubscribed machine. The determinism and resume tests use two.
    o.threads = 1;
    o.config.lr = 3e-4;
    o.config.val_fraction = 0.2;
    o.seed = 3;
    o.progress = false;
    return o;
  }
};

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// Every tensor (parameters and optimiser state) bit for bit.
void expect_same_tensors(const Checkpoint& a, const Checkpoint& b) {
  ASSERT_EQ(a.parameters.size(), b.parameters.size());
  for (size_t i = 0; i < a.parameters.size(); ++i) {
    EXPECT_EQ(a.parameters[i].name, b.parameters[i].name);
    EXPECT_EQ(0, std::memcmp(a.parameters[i].values.data(), b.parameters[i].values.data(),
                             a.parameters[i].values.size() * sizeof(float)))
        << a.parameters[i].name;
  }
  ASSERT_EQ(a.optimizer.size(), b.optimizer.size());
  for (const auto& [kind, tensors] : a.optimizer) {
    const auto& other = b.optimizer.at(kind);
    ASSERT_EQ(tensors.size(), other.size());
    for (size_t i = 0; i < tensors.size(); ++i) EXPECT_EQ(tensors[i].values, other[i].values) << kind << "/" << tensors[i].name;
  }
  EXPECT_EQ(a.optimizer_json, b.optimizer_json);
}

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
#if defined(__AVX512F__)
  const bool same_kernel = trained.at("gemm") == nn::gemm_backend_name(nn::gemm_backend());
#else
  const bool same_kernel = false;
#endif
  if (same_kernel) {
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

// ---- predict and the learned policy --------------------------------------------------------

TEST_F(TrainerTest, PredictWritesEveryStateInDatasetOrder) {
  const std::string d = dataset("d", 2, 3, 5);
  for (ModelKind kind : {ModelKind::gated_attention, ModelKind::concat}) {
    TrainOptions o = options(d, path("c.h5"));
    o.model = kind;
    o.config.epochs = 1;
    train(o);
    PredictOptions p{path("c.h5"), {d}, path("p.h5"), 7, 1, false};
    const PredictResult r = predict(p);
    EXPECT_EQ(r.states, 30u);
    h5::File f = h5::File::open_read(path("p.h5"));
    std::vector<uint64_t> shape;
    const std::vector<float> probs = f.read_float("probabilities", &shape);
    EXPECT_EQ(shape, (std::vector<uint64_t>{30, 3}));
    const bool ga = kind == ModelKind::gated_attention;
    EXPECT_EQ(f.exists("attention"), ga);
    std::vector<float> attention;
    if (ga) {
      attention = f.read_float("attention", &shape);
      EXPECT_EQ(shape, (std::vector<uint64_t>{30, 64}));
    }
    const std::vector<int32_t> shard = f.read_int32("shard"), row = f.read_int32("row");
    for (int i = 0; i < 30; ++i) {
      EXPECT_EQ(shard[i], i / 15);
      EXPECT_EQ(row[i], i % 15);
      EXPECT_NEAR(probs[3 * i] + probs[3 * i + 1] + probs[3 * i + 2], 1.0f, 1e-5f);
    }
    // One state against the model run on its own.
    TrainingData data({d});
    auto model = load_model(path("c.h5"));
    BatchPlan plan;
    plan.states = {StateRef{1, 4}};
    plan.batch_size = 1;
    plan.prefetch = false;
    BatchStream one(data, std::move(plan));
    Batch b;
    ASSERT_TRUE(one.next(b));
    model->forward(b.images.data(), b.tokens, b.layout);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(probs[3 * 19 + c], model->probabilities()[c], 1e-5f);
    if (ga) {
      for (int c = 0; c < 64; ++c) EXPECT_NEAR(attention[64 * 19 + c], model->attention()[c], 1e-5f);
    }
  }
}

TEST_F(TrainerTest, LearnedPolicyActsAsTheArgmaxOfTheNetwork) {
  const std::string d = dataset("d", 1, 4, 5);
  TrainOptions o = options(d, path("c.h5"));
  o.config.epochs = 3;
  o.config.val_fraction = 0;
  train(o);
  TrainingData data({d});
  const auto& shard = data.shards()[0];
  // Observations: the dataset's frames with episodes of their instructions.
  const size_t n = shard.num_steps();
  std::vector<uint8_t> frames(n * shard.frame_bytes());
  std::vector<Episode> episodes(n);
  std::vector<AgentState> states(n);
  std::vector<Observation> obs(n);
  std::vector<std::vector<int>> tokens(n);
  for (size_t i = 0; i < n; ++i) {
    shard.read_frame(i, frames.data() + i * shard.frame_bytes());
    const auto& ep = shard.episodes()[shard.steps()[i].episode];
    episodes[i].instruction_id = ep.instruction_id;
    tokens[i] = Catalog::standard().instruction(ep.instruction_id).tokens;
    obs[i] = Observation{&episodes[i], &states[i], frames.data() + i * shard.frame_bytes()};
  }
  auto policy = load_learned_policy(path("c.h5"), 1);
  EXPECT_EQ(policy->height(), kH);
  EXPECT_EQ(policy->width(), kW);
  EXPECT_TRUE(policy->needs_frames());
  std::vector<Action> actions, again;
  policy->act(obs, actions);
  policy->act(obs, again);
  EXPECT_EQ(actions, again);  // deterministic
  // The network on the same batch, by hand.
  auto model = load_model(path("c.h5"));
  std::vector<float> x(frames.size());
  for (size_t k = 0; k < x.size(); ++k) x[k] = frames[k] / 255.0f;
  model->forward(x.data(), tokens, FrameLayout::hwc);
  size_t agree_with_oracle = 0;
  for (size_t i = 0; i < n; ++i) {
    EXPECT_EQ(static_cast<int>(actions[i]), argmax(model->probabilities() + 3 * i, 3)) << i;
    agree_with_oracle += static_cast<int>(actions[i]) == shard.steps()[i].oracle_action;
  }
  EXPECT_GT(agree_with_oracle, n / 2);  // it learned something: the bar tells the action
  // A batch larger than the policy's chunk is split, with the same result.
  LearnedPolicy small(load_model(path("c.h5")), 1, 3);
  std::vector<Action> chunked;
  small.act(obs, chunked);
  EXPECT_EQ(chunked, actions);
}

TEST(LearnedPolicyTest, DrawFollowsTheCumulativeProbabilities) {
  const float p[3] = {0.2f, 0.5f, 0.3f};
  EXPECT_EQ(draw(p, 3, 0.0), 0);
  EXPECT_EQ(draw(p, 3, 0.19), 0);
  EXPECT_EQ(draw(p, 3, 0.21), 1);
  EXPECT_EQ(draw(p, 3, 0.69), 1);
  EXPECT_EQ(draw(p, 3, 0.71), 2);
  const float short_sum[3] = {0.2f, 0.2f, 0.2f};  // rounding short of 1: the last index
  EXPECT_EQ(draw(short_sum, 3, 0.9), 2);
  EXPECT_EQ(parse_action_choice("sample"), ActionChoice::sample);
  EXPECT_EQ(action_choice_name(parse_action_choice("greedy")), "greedy");
  EXPECT_THROW(parse_action_choice("random"), std::invalid_argument);
}

// A network wired to one fixed distribution (softmax of the policy bias, everything else
// zero): the sampled policy must draw each action about as often as its probability, the
// same way on every call, while the greedy one always takes the most probable.
TEST_F(TrainerTest, SampledPolicyDrawsFromTheNetworksProbabilities) {
  auto wired = [&] {
    ModelConfig c;
    c.height = kH, c.width = kW, c.fc = 3;
    c.vocabulary = static_cast<int>(model_vocabulary().size());
    auto model = std::make_unique<Model>(c, 1);
    for (const char* name : {"fc.weight", "fc.bias", "policy.weight"}) {
      auto& v = model->parameter(name).value;
      std::fill(v.begin(), v.end(), 0.0f);
    }
    auto& b = model->parameter("policy.bias").value;
    b = {std::log(0.2f), std::log(0.5f), std::log(0.3f)};  // probabilities 0.2, 0.5, 0.3
    return model;
  };
  LearnedPolicy sampled(wired(), 1, 64, ActionChoice::sample), greedy(wired(), 1);
  EXPECT_EQ(sampled.name(), "learned-ga-sampled");
  EXPECT_EQ(greedy.name(), "learned-ga");
  std::vector<uint8_t> frame(static_cast<size_t>(kH) * kW * 3, 100);
  const int n = 600;
  std::vector<Episode> episodes(n);
  std::vector<AgentState> states(n);
  std::vector<Observation> obs(n);
  for (int i = 0; i < n; ++i) {
    episodes[i].seed = 1000 + i / 6;  // 100 episodes at steps 0..5
    states[i].steps = i % 6;
    obs[i] = Observation{&episodes[i], &states[i], frame.data()};
  }
  std::vector<Action> actions, again, argmax_actions;
  sampled.act(obs, actions);
  sampled.act(obs, again);
  EXPECT_EQ(actions, again);
  int counts[3] = {0, 0, 0};
  for (Action a : actions) ++counts[static_cast<int>(a)];
  // Binomial standard deviations at n = 600: about 10, 12 and 11.
  EXPECT_NEAR(counts[0], 120, 45);
  EXPECT_NEAR(counts[1], 300, 50);
  EXPECT_NEAR(counts[2], 180, 45);
  greedy.act(obs, argmax_actions);
  EXPECT_EQ(argmax_actions, std::vector<Action>(n, static_cast<Action>(1)));
}

// ---- the command line ---------------------------------------------------------------------

struct CommandRun {
  int code;
  std::string out, err;
};

CommandRun run(const std::string& args, const std::string& dir) {
  const std::string out = dir + "/stdout.txt", err = dir + "/stderr.txt";
  const int status = std::system((std::string(RAYGATE_BINARY) + " " + args + " >" + out + " 2>" + err).c_str());
  auto slurp = [](const std::string& p) {
    std::ifstream f(p);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  };
  return {WEXITSTATUS(status), slurp(out), slurp(err)};
}

TEST_F(TrainerTest, CommandLineTrainsResumesAndPredicts) {
  const std::string d = dataset("d");
  const std::string ck = path("cli.h5");
  // The paper's recipe: the synthetic frames are no scenes the relabelling could replay.
  CommandRun r = run("train --data " + d + " --recipe paper --model concat --epochs 1 --batch 8 --seed 2 --threads 1 --loss ce --out " + ck +
                  " --json",
              dir_.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "\"epochs_done\":1")) << r.out;
  EXPECT_TRUE(contains(r.err, "epoch 1/1")) << r.err;
  EXPECT_TRUE(contains(r.err, "samples/s")) << r.err;
  EXPECT_TRUE(contains(r.err, "val accuracy")) << r.err;
  // Resume to 2 epochs with only --epochs given: the rest comes from the checkpoint.
  r = run("train --resume " + ck + " --epochs 2 --quiet", dir_.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const Checkpoint c = load_checkpoint(ck);
  EXPECT_EQ(c.epoch, 2);
  EXPECT_EQ(c.model_kind, "concat");
  EXPECT_TRUE(contains(c.train_config_json, "\"loss\":\"cross-entropy\"")) << c.train_config_json;

  r = run("predict --threads 1 --checkpoint " + ck + " --data " + d + " --out " + path("p.h5") + " --json", dir_.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "\"states\":36")) << r.out;

  // Bad input: one line, exit 1, no HDF5 stack.
  std::ofstream(path("junk.h5")) << "not a checkpoint";
  r = run("predict --checkpoint " + path("junk.h5") + " --data " + d + " --out " + path("q.h5"), dir_.string());
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "raygate: error: " + path("junk.h5") + ": not an HDF5 file\n");
  r = run("train --data " + d + " --out " + path("x.h5") + " --lr nan", dir_.string());
  EXPECT_NE(r.code, 0);
  r = run("train --data " + d + " --out " + path("x.h5") + " --model lstm", dir_.string());
  EXPECT_NE(r.code, 0);
  EXPECT_TRUE(contains(r.err, "--model")) << r.err;
}

TEST_F(TrainerTest, MemoryBenchReportsEachRunsPeakRss) {
  bench::TrainMemoryOptions o;
  o.raygate = RAYGATE_BINARY;
  o.work_dir = path("bench");
  o.shard_counts = {1, 2};
  o.data = {2, 4, kH, kW, 1};
  o.batch = 4;
  o.threads = 1;
  const bench::TrainMemoryReport r = bench::run_train_memory_bench(o);
  ASSERT_EQ(r.runs.size(), 2u);
  EXPECT_EQ(r.runs[0].states, 8u);
  EXPECT_EQ(r.runs[1].states, 16u);
  for (const auto& run : r.runs) {
    EXPECT_GT(run.max_rss_mb, 5.0);  // a real process's peak, not zero
    EXPECT_LT(run.max_rss_mb, 2000.0);
  }
  EXPECT_TRUE(fs::exists(path("bench/ckpt-2.h5")));
  EXPECT_TRUE(contains(bench::to_json(r), "\"max_rss_mb\""));
  EXPECT_TRUE(contains(bench::to_text(r), "max RSS MB"));
}

// PyTorch loads the checkpoint and agrees with `raygate predict` (when torch is installed).
TEST_F(TrainerTest, PyTorchLoadsTheCheckpointAndAgrees) {
  RAYGATE_REQUIRE(python_can_import("torch, h5py"), "/usr/bin/python3 has no torch or h5py");
  const std::string d = dataset("d", 2, 2, 4);
  // The paper's recipe: the synthetic frames are no scenes the relabelling could replay.
  const std::vector<std::pair<std::string, std::string>> models = {{"ga", "--model ga --recipe paper"},
                                                                   {"concat", "--model concat --recipe paper"}};
  for (const auto& [name, flags] : models) {
    const std::string ck = path(name + ".h5"), preds = path(name + "-p.h5");
    CommandRun r = run("train --data " + d + " " + flags + " --epochs 1 --batch 4 --threads 1 --quiet --out " + ck,
                       dir_.string());
    ASSERT_EQ(r.code, 0) << r.err;
    r = run("predict --quiet --threads 1 --checkpoint " + ck + " --data " + d + " --out " + preds, dir_.string());
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string cmd = std::string("/usr/bin/python3 ") + RAYGATE_SOURCE_DIR + "/scripts/load_checkpoint.py " + ck +
                            " --compare " + preds + " --data " + d + " >" + path("py.txt") + " 2>&1";
    const int status = std::system(cmd.c_str());
    std::ifstream f(path("py.txt"));
    std::stringstream s;
    s << f.rdbuf();
    EXPECT_EQ(WEXITSTATUS(status), 0) << s.str();
    EXPECT_TRUE(contains(s.str(), "compared 16 states")) << s.str();
  }
}

}  // namespace
}  // namespace raygate::train
