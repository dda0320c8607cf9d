// After training: `raygate predict`, the learned policy (greedy and sampled), the command
// line's train/resume/predict, the memory benchmark and PyTorch's reading of the checkpoint.
#include "tests/trainer_fixture.hpp"

namespace raygate::train {
namespace {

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

// `raygate train --model ga-lstm` without tuning flags trains at the recurrent network's
// measured defaults (whole episodes, 12 epochs); a flag given still wins.
TEST_F(TrainerTest, CommandLineTrainsGaLstmAtItsOwnDefaults) {
  const std::string d = dataset("d", 1, 4, 4);
  const std::string ck = path("lstm.h5");
  CommandRun r = run("train --data " + d + " --model ga-lstm --threads 1 --quiet --out " + ck, dir_.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(load_checkpoint_header(ck).epoch, 12);
  const TrainConfig c = TrainOptions::from_json(load_checkpoint_header(ck).train_config_json).config;
  EXPECT_EQ(c, TrainConfig::recurrent());
  EXPECT_EQ(c.relabel, 0);
  EXPECT_EQ(c.frame_instructions, 1);
  EXPECT_FALSE(c.drop_repeats);
  EXPECT_EQ(c.lr, TrainConfig().lr);
  r = run("train --data " + d + " --model ga-lstm --epochs 2 --threads 1 --quiet --out " + path("two.h5"), dir_.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(load_checkpoint_header(path("two.h5")).epoch, 2);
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

