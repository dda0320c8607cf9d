// The Concat and Gated-Attention networks: PyTorch-named parameters and exact counts, shapes,
// the whole network's gradient against central finite differences (double, small image),
// batching of instructions, layouts, determinism and a short training run.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numeric>
#include <set>

#include <nlohmann/json.hpp>

#include "generator/random.hpp"
#include "train/model.hpp"
#include "train/nn/threads.hpp"

namespace raygate::train {
namespace {

ModelConfig small_config(ModelKind kind) {
  ModelConfig c;
  c.kind = kind;
  c.height = 52, c.width = 68;  // conv outputs 12x16, 5x7, 1x2
  c.embedding = 4, c.hidden = 6, c.fc = 10;
  return c;
}

template <class T>
std::vector<T> random_frames(const ModelConfig& c, int batch, uint64_t seed) {
  Random rng(seed);
  std::vector<T> f(static_cast<size_t>(batch) * 3 * c.height * c.width);
  for (T& v : f) v = static_cast<T>(rng.uniform());
  return f;
}

const std::vector<std::vector<int>> kInstructions{{0, 1, 2, 4, 10}, {0, 1, 2, 16}, {0, 1, 2, 4, 10}};
const std::vector<int> kActions{2, 0, 1};
const std::vector<int> kPrevious{3, 0, 2};  // none (an episode's start), turn left, forward

TEST(Model, ParametersFollowPyTorchStateDict) {
  Model ga(ModelConfig{});
  std::vector<std::string> names;
  std::vector<std::vector<int>> shapes;
  for (auto* p : ga.parameters()) names.push_back(p->name), shapes.push_back(p->shape);
  EXPECT_EQ(names, (std::vector<std::string>{"conv1.weight", "conv1.bias", "conv2.weight", "conv2.bias", "conv3.weight",
                                             "conv3.bias", "embedding.weight", "gru.weight_ih_l0", "gru.weight_hh_l0",
                                             "gru.bias_ih_l0", "gru.bias_hh_l0", "attention.weight", "attention.bias",
                                             "fc.weight", "fc.bias", "policy.weight", "policy.bias"}));
  EXPECT_EQ(shapes[0], (std::vector<int>{128, 3, 8, 8}));
  EXPECT_EQ(shapes[2], (std::vector<int>{64, 128, 4, 4}));
  EXPECT_EQ(shapes[6], (std::vector<int>{17, 32}));
  EXPECT_EQ(shapes[7], (std::vector<int>{768, 32}));
  EXPECT_EQ(shapes[8], (std::vector<int>{768, 256}));
  EXPECT_EQ(shapes[11], (std::vector<int>{64, 256}));
  EXPECT_EQ(shapes[13], (std::vector<int>{512, 8704}));
  EXPECT_EQ(shapes[15], (std::vector<int>{3, 512}));
  EXPECT_EQ(ga.parameter_count(), 4919651u);
  EXPECT_EQ(ga.feature_size(), 8704);
  EXPECT_EQ(ga.conv_shape(2).out_height(), 8);
  EXPECT_EQ(ga.conv_shape(2).out_width(), 17);

  ModelConfig cc;
  cc.kind = ModelKind::concat;
  Model concat(cc);
  EXPECT_EQ(concat.parameter("fc.weight").shape, (std::vector<int>{512, 8960}));
  EXPECT_THROW(concat.parameter("attention.weight"), std::runtime_error);
  EXPECT_EQ(concat.parameter_count(), 5034275u);
  // With a 256-wide GRU input the counts meet the paper's (docs/model.md).
  ModelConfig wide;
  wide.embedding = 256;
  EXPECT_NEAR(Model(wide).parameter_count() - 17 * 256 + 17 * 32, 5.09e6, 0.005e6);
}

TEST(Model, InitialisationIsSeededAndPyTorchLike) {
  Model a(ModelConfig{}, 5), b(ModelConfig{}, 5), c(ModelConfig{}, 6);
  EXPECT_EQ(a.parameter("fc.weight").value, b.parameter("fc.weight").value);
  EXPECT_NE(a.parameter("fc.weight").value, c.parameter("fc.weight").value);
  const auto& w = a.parameter("conv2.weight").value;  // U(-1/sqrt(2048), 1/sqrt(2048))
  const float bound = 1 / std::sqrt(2048.f);
  float lo = 1, hi = -1;
  for (float v : w) lo = std::min(lo, v), hi = std::max(hi, v);
  EXPECT_GE(lo, -bound);
  EXPECT_LE(hi, bound);
  EXPECT_LT(lo, -0.98f * bound);
  const auto& e = a.parameter("embedding.weight").value;  // N(0, 1)
  const double mean = std::accumulate(e.begin(), e.end(), 0.0) / e.size();
  double var = 0;
  for (float v : e) var += (v - mean) * (v - mean);
  EXPECT_NEAR(mean, 0, 0.15);
  EXPECT_NEAR(var / e.size(), 1, 0.2);
}

TEST(Model, RejectsBadInput) {
  ModelConfig tiny;
  tiny.height = 40;
  EXPECT_THROW(Model{tiny}, std::runtime_error);
  Model m(small_config(ModelKind::gated_attention));
  auto frames = random_frames<float>(m.config(), 1, 1);
  try {
    m.forward(frames.data(), {{0, 1, 17}});
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("outside the vocabulary"), std::string::npos) << e.what();
  }
  EXPECT_THROW(m.forward(frames.data(), {}), std::runtime_error);
  EXPECT_THROW(parse_model_kind("lstm"), std::runtime_error);
}

TEST(Model, OutputsAreProbabilitiesAndGates) {
  for (ModelKind kind : {ModelKind::gated_attention, ModelKind::concat}) {
    Model m(small_config(kind), 3);
    auto frames = random_frames<float>(m.config(), 3, 2);
    m.forward(frames.data(), kInstructions);
    for (int b = 0; b < 3; ++b) {
      const float* p = m.probabilities() + 3 * b;
      EXPECT_NEAR(p[0] + p[1] + p[2], 1.f, 1e-6);
      for (int a = 0; a < 3; ++a) EXPECT_GT(p[a], 0.f);
    }
    if (kind == ModelKind::gated_attention) {
      ASSERT_NE(m.attention(), nullptr);
      for (int i = 0; i < 3 * 64; ++i) EXPECT_TRUE(m.attention()[i] > 0 && m.attention()[i] < 1);
      // Same instruction, same gates (samples 0 and 2).
      for (int i = 0; i < 64; ++i) EXPECT_EQ(m.attention()[i], m.attention()[128 + i]);
    } else {
      EXPECT_EQ(m.attention(), nullptr);
    }
  }
}

// The whole network's backward against central differences of its loss, in double.
template <class Objective>
void check_network_gradient(ModelKind kind, Objective objective, const char* what) {
  SCOPED_TRACE(what);
  nn::set_threads(1);  // the threaded paths are checked layer by layer
  Network<double> net(small_config(kind), 9);
  const auto frames = random_frames<double>(net.config(), 3, 4);
  net.zero_grad();
  net.forward(frames.data(), kInstructions, FrameLayout::chw);
  objective(net, true);
  Random pick(77);
  int checked = 0;
  for (auto* p : net.parameters()) {
    const int samples = static_cast<int>(std::min<size_t>(p->size(), 6));
    for (int s = 0; s < samples; ++s) {
      const size_t i = p->size() <= 6 ? s : pick.below(p->size());
      const double keep = p->value[i], h = 1e-6;
      p->value[i] = keep + h;
      net.forward(frames.data(), kInstructions, FrameLayout::chw);
      const double up = objective(net, false);
      p->value[i] = keep - h;
      net.forward(frames.data(), kInstructions, FrameLayout::chw);
      const double down = objective(net, false);
      p->value[i] = keep;
      const double fd = (up - down) / (2 * h), analytic = p->grad[i];
      EXPECT_NEAR(analytic, fd, 1e-8 + 1e-5 * std::fabs(fd)) << p->name << "[" << i << "]";
      ++checked;
    }
  }
  EXPECT_GT(checked, 80);
}

TEST(Model, WholeNetworkGradientMatchesFiniteDifferences) {
  for (auto [kind, loss] : {std::pair{ModelKind::gated_attention, LossKind::huber},
                            std::pair{ModelKind::concat, LossKind::cross_entropy}}) {
    {
      auto objective = [loss](Network<double>& net, bool backward) {
        if (backward) return net.backward(kActions.data(), loss);
        std::vector<double> d(9);
        return loss == LossKind::huber ? huber_loss(net.probabilities(), kActions.data(), 3, 3, d.data())
                                       : cross_entropy_loss(net.logits(), kActions.data(), 3, 3, d.data());
      };
      const std::string what = model_kind_name(kind) + " " + loss_kind_name(loss);
      check_network_gradient(kind, objective, what.c_str());
    }
  }
}

TEST(Model, BackwardAccumulates) {
  Network<double> net(small_config(ModelKind::gated_attention), 2);
  const auto frames = random_frames<double>(net.config(), 3, 5);
  net.forward(frames.data(), kInstructions);
  net.zero_grad();
  net.backward(kActions.data(), LossKind::huber);
  std::vector<std::vector<double>> once;
  for (auto* p : net.parameters()) once.push_back(p->grad);
  net.backward(kActions.data(), LossKind::huber);
  auto params = net.parameters();
  for (size_t k = 0; k < params.size(); ++k)
    for (size_t i = 0; i < once[k].size(); i += 97) ASSERT_NEAR(params[k]->grad[i], 2 * once[k][i], 1e-12 + 1e-9 * std::fabs(once[k][i]));
}

TEST(Model, BatchEqualsSeparateSamplesAndLayoutsAgree) {
  Network<double> net(small_config(ModelKind::gated_attention), 4);
  const auto& c = net.config();
  const auto frames = random_frames<double>(c, 3, 6);
  net.forward(frames.data(), kInstructions);
  const std::vector<double> batched(net.probabilities(), net.probabilities() + 9);
  const size_t n = 3 * c.height * c.width;
  for (int b = 0; b < 3; ++b) {
    net.forward(frames.data() + b * n, {kInstructions[b]});
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(net.probabilities()[a], batched[3 * b + a], 1e-12);
  }
  std::vector<double> hwc(frames.size());
  const int HW = c.height * c.width;
  for (int b = 0; b < 3; ++b)
    for (int p = 0; p < HW; ++p)
      for (int ch = 0; ch < 3; ++ch) hwc[(b * HW + p) * 3 + ch] = frames[(b * 3 + ch) * HW + p];
  net.forward(hwc.data(), kInstructions, FrameLayout::hwc);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(net.probabilities()[i], batched[i]);
}

// Samples that share a frame (frame_of) are the same as the frame given once per sample:
// the same outputs, and the convolutions' gradient is the sum over the frame's samples.
TEST(Model, SharedFramesEqualRepeatedFrames) {
  for (ModelKind kind : {ModelKind::gated_attention, ModelKind::concat}) {
    Network<double> shared(small_config(kind), 9), repeated(small_config(kind), 9);
    const auto& c = shared.config();
    const size_t n = 3 * c.height * c.width;
    const auto two = random_frames<double>(c, 2, 10);
    // Samples 0 and 2 show frame 1, sample 1 shows frame 0.
    const std::vector<int> frame_of{1, 0, 1};
    std::vector<double> copies;
    for (int f : frame_of) copies.insert(copies.end(), two.begin() + f * n, two.begin() + (f + 1) * n);
    shared.zero_grad();
    repeated.zero_grad();
    shared.forward(two.data(), kInstructions, FrameLayout::chw, frame_of);
    repeated.forward(copies.data(), kInstructions);
    EXPECT_EQ(shared.frames(), 2);
    EXPECT_EQ(repeated.frames(), 3);
    for (int i = 0; i < 9; ++i) EXPECT_NEAR(shared.logits()[i], repeated.logits()[i], 1e-12);
    const double ls = shared.backward(kActions.data(), LossKind::cross_entropy);
    const double lr = repeated.backward(kActions.data(), LossKind::cross_entropy);
    EXPECT_NEAR(ls, lr, 1e-12);
    const auto ps = shared.parameters(), pr = repeated.parameters();
    for (size_t k = 0; k < ps.size(); ++k) {
      double scale = 0;
      for (double g : pr[k]->grad) scale = std::max(scale, std::fabs(g));
      ASSERT_GT(scale, 0) << ps[k]->name;
      for (size_t i = 0; i < ps[k]->grad.size(); ++i)
        ASSERT_NEAR(ps[k]->grad[i], pr[k]->grad[i], 1e-10 * scale) << model_kind_name(kind) << " " << ps[k]->name;
    }
  }
  Network<double> net(small_config(ModelKind::gated_attention), 9);
  const auto two = random_frames<double>(net.config(), 2, 10);
  EXPECT_THROW(net.forward(two.data(), kInstructions, FrameLayout::chw, {0, 1}), std::runtime_error);
  EXPECT_THROW(net.forward(two.data(), kInstructions, FrameLayout::chw, {0, -1, 1}), std::runtime_error);
}

TEST(Model, FloatMatchesDouble) {
  const ModelConfig c = small_config(ModelKind::concat);
  Model f(c, 8);
  Network<double> d(c, 8);
  const auto frames = random_frames<double>(c, 3, 7);
  const std::vector<float> framesf(frames.begin(), frames.end());
  auto pf = f.parameters();
  auto pd = d.parameters();
  for (size_t k = 0; k < pf.size(); ++k) pd[k]->value.assign(pf[k]->value.begin(), pf[k]->value.end());
  f.forward(framesf.data(), kInstructions);
  d.forward(frames.data(), kInstructions);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(f.logits()[i], d.logits()[i], 1e-5);
}

TEST(Model, TrainingIsBitwiseDeterministicForAThreadCount) {
  nn::set_threads(2);
  const ModelConfig c = small_config(ModelKind::gated_attention);
  auto frames = random_frames<float>(c, 3, 8);
  std::vector<std::vector<float>> finals;
  for (int run = 0; run < 2; ++run) {
    std::vector<char> shift(run * 40 + 8);  // moves later allocations: alignment must not matter
    Model m(c, 10);
    RMSProp<float> opt(m.parameters(), RMSPropOptions{});
    for (int step = 0; step < 8; ++step)
      train_step(m, opt, frames.data(), kInstructions, kActions.data(), LossKind::huber);
    for (auto* p : m.parameters()) finals.push_back(p->value);
  }
  const size_t n = finals.size() / 2;
  for (size_t k = 0; k < n; ++k) EXPECT_EQ(finals[k], finals[n + k]) << "parameter " << k;
}

TEST(Model, LearnsASmallBatch) {
  nn::set_threads(1);
  const ModelConfig c = small_config(ModelKind::gated_attention);
  auto frames = random_frames<float>(c, 3, 8);
  RMSPropOptions o;
  o.lr = 3e-3;
  Model m(c, 10);
  RMSProp<float> opt(m.parameters(), o);
  double first = 0, last = 0;
  for (int step = 0; step < 60; ++step) {
    last = train_step(m, opt, frames.data(), kInstructions, kActions.data(), LossKind::huber);
    if (step == 0) first = last;
  }
  EXPECT_LT(last, 0.5 * first);
  m.forward(frames.data(), kInstructions);
  for (int b = 0; b < 3; ++b) {  // the oracle's action is now the most probable
    const float* p = m.probabilities() + 3 * b;
    EXPECT_EQ(std::max_element(p, p + 3) - p, kActions[b]) << "sample " << b;
  }
}

std::string run(const std::string& args, int* status) {
  const std::string cmd = std::string(RAYGATE_BINARY) + " " + args + " 2>&1";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  std::string out;
  std::array<char, 4096> buf;
  while (size_t n = fread(buf.data(), 1, buf.size(), pipe.get())) out.append(buf.data(), n);
  *status = pclose(pipe.release());
  return out;
}

TEST(ModelCommand, PrintsShapesCountsAndThePapersFigure) {
  int status = 0;
  const std::string ga = run("model --model ga", &status);
  EXPECT_EQ(status, 0) << ga;
  for (const char* s : {"64x8x17", "conv1.weight", "[768, 32]", "[512, 8704]", "4919651", "5.09M"})
    EXPECT_NE(ga.find(s), std::string::npos) << s << "\n" << ga;
  const std::string concat = run("model --model concat --height 84 --width 150", &status);
  EXPECT_EQ(status, 0) << concat;
  EXPECT_EQ(concat.find("attention.weight"), std::string::npos);
  EXPECT_NE(concat.find("5.21M"), std::string::npos) << concat;
  const std::string bad = run("model --model lstm", &status);
  EXPECT_NE(status, 0);
}

TEST(ModelCommand, BenchTrainAndInferReportJson) {
  for (const char* what : {"train", "infer"}) {
    int status = 0;
    const std::string out = run(std::string("bench ") + what +
                                    " --model concat --height 52 --width 68 --batch 4 --steps 1 --warmup 0 --threads 2 "
                                    "--gemm-seconds 0.05 --json",
                                &status);
    ASSERT_EQ(status, 0) << out;
    const auto j = nlohmann::json::parse(out);
    EXPECT_GT(j.at("samples_per_second").get<double>(), 0);
    EXPECT_GT(j.at("gemm_gflops").get<double>(), 0);
    EXPECT_GT(j.at("roofline_samples_per_second").get<double>(), 0);
    EXPECT_GT(j.at("share_of_roofline").get<double>(), 0);
    EXPECT_EQ(j.at("batch").get<int>(), 4);
  }
}

}  // namespace
}  // namespace raygate::train
