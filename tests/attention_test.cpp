// The Ceres probe finds the informative dimension of synthetic data; attribute probes over
// synthetic attention vectors find the planted colour and type dimensions; the heatmap
// has one row per instruction in grouped order with test instructions marked.
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "eval/attention.hpp"
#include "eval/probe.hpp"

namespace raygate::eval {
namespace {

TEST(ProbeTest, RecoversTheInformativeDimension) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 1);
  const int n = 300, dims = 64, informative = 37;
  std::vector<std::vector<double>> x(n, std::vector<double>(dims));
  std::vector<int> y(n);
  for (int i = 0; i < n; ++i) {
    y[i] = i % 3 == 0;
    for (int d = 0; d < dims; ++d) x[i][d] = 0.5 + 0.1 * noise(rng);
    x[i][informative] = (y[i] ? 0.8 : 0.2) + 0.05 * noise(rng);  // separable on this one only
  }
  ProbeFit fit = fit_probe(x, y);
  ASSERT_FALSE(fit.top_dims.empty());
  EXPECT_EQ(fit.top_dims.front(), informative);
  EXPECT_GT(fit.weights[informative], 0);
  EXPECT_EQ(fit.train_accuracy, 1.0);
  EXPECT_EQ(fit.positives, n / 3);
  EXPECT_EQ(fit.samples, n);
  // The informative weight dominates every other one.
  for (int d = 0; d < dims; ++d)
    if (d != informative) {
      EXPECT_LT(std::abs(fit.weights[d]), 0.5 * std::abs(fit.weights[informative])) << d;
    }
}

TEST(ProbeTest, NegativeDimensionGetsNegativeWeight) {
  std::vector<std::vector<double>> x;
  std::vector<int> y;
  for (int i = 0; i < 40; ++i) {
    x.push_back({0.3 + 0.01 * (i % 5), i % 2 ? 0.1 : 0.9, 0.5});
    y.push_back(i % 2);
  }
  ProbeFit fit = fit_probe(x, y);
  EXPECT_EQ(fit.top_dims.front(), 1);
  EXPECT_LT(fit.weights[1], 0);
  EXPECT_EQ(fit.weights[2], 0);  // a constant dimension carries nothing
  EXPECT_EQ(fit.train_accuracy, 1.0);
}

TEST(ProbeTest, RejectsBadInput) {
  EXPECT_THROW(fit_probe({}, {}), std::invalid_argument);
  EXPECT_THROW(fit_probe({{1, 2}, {1}}, {0, 1}), std::invalid_argument);
  EXPECT_THROW(fit_probe({{1}, {2}}, {0, 2}), std::invalid_argument);
  EXPECT_THROW(fit_probe({{1}, {2}}, {0}), std::invalid_argument);
}

// Attention vectors where dimension 3 lights up for "red" and 11 for "torch", the rest noise.
std::vector<AttentionRow> planted_rows(const Catalog& catalog) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.3f, 0.7f);
  std::vector<AttentionRow> rows;
  for (const Instruction& in : catalog.instructions()) {
    AttentionRow r;
    r.instruction_id = in.id;
    r.values.resize(64);
    for (float& v : r.values) v = u(rng);
    const Description& d = in.description;
    r.values[3] = d.colour == Colour::Red ? 0.95f : 0.05f;
    r.values[11] = d.type == ObjectType::Torch ? 0.9f : 0.1f;
    rows.push_back(std::move(r));
  }
  return rows;
}

TEST(AttentionProbeTest, FindsPlantedColourAndTypeDimensions) {
  const Catalog& catalog = Catalog::standard();
  std::vector<AttributeProbe> probes = probe_attributes(planted_rows(catalog), catalog);
  bool saw_red = false, saw_torch = false;
  std::set<std::string> attributes;
  for (const AttributeProbe& p : probes) {
    attributes.insert(p.attribute);
    if (p.attribute == "colour" && p.value == "red") {
      saw_red = true;
      EXPECT_EQ(p.fit.top_dims.front(), 3);
      EXPECT_EQ(p.fit.train_accuracy, 1.0);
      EXPECT_GT(p.test_samples, 0);
      EXPECT_EQ(p.test_accuracy, 1.0);  // red test instructions use the same dimension
    }
    if (p.attribute == "type" && p.value == "torch") {
      saw_torch = true;
      EXPECT_EQ(p.fit.top_dims.front(), 11);
    }
  }
  EXPECT_TRUE(saw_red);
  EXPECT_TRUE(saw_torch);
  EXPECT_EQ(attributes, (std::set<std::string>{"colour", "type", "size"}));
  nlohmann::json j = probes_to_json(probes);
  ASSERT_EQ(j.size(), probes.size());
  EXPECT_TRUE(j[0].contains("top_dims"));
  EXPECT_TRUE(j[0].contains("train_accuracy"));
  EXPECT_NE(probes_to_text(probes).find("colour=red: top dims 3("), std::string::npos);
}

TEST(AttentionHeatmapTest, FigureOrderGroupsByTypeThenColour) {
  const Catalog& catalog = Catalog::standard();
  std::vector<int> order = figure_order(catalog);
  ASSERT_EQ(order.size(), catalog.instructions().size());
  EXPECT_EQ(std::set<int>(order.begin(), order.end()).size(), order.size());
  // Types never interleave: once a group is left it never comes back.
  std::vector<std::string> groups;
  for (int id : order) {
    const Description& d = catalog.instruction(id).description;
    std::string g = d.type ? to_string(*d.type) : "object";
    if (groups.empty() || groups.back() != g) groups.push_back(g);
  }
  EXPECT_EQ(groups, (std::vector<std::string>{"torch", "pillar", "keycard", "skullkey", "armor", "object"}));
}

TEST(AttentionHeatmapTest, OneRowPerInstructionAndTestRowsMarked) {
  const Catalog& catalog = Catalog::standard();
  std::vector<AttentionRow> rows = planted_rows(catalog);
  cv::Mat img = attention_heatmap(rows, catalog);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.type(), CV_8UC3);
  EXPECT_GE(img.rows, 70 * 14);  // one 14-pixel row per instruction
  EXPECT_GE(img.cols, 64 * 10);
  // Orange test tabs: the column with the most orange pixels holds 15 runs of them.
  const cv::Vec3b orange(0, 140, 255);
  int tab_x = -1, best = 0;
  for (int x = 0; x < img.cols; ++x) {
    int count = 0;
    for (int y = 0; y < img.rows; ++y) count += img.at<cv::Vec3b>(y, x) == orange;
    if (count > best) best = count, tab_x = x;
  }
  ASSERT_GE(tab_x, 0);
  int runs = 0;
  bool in = false;
  for (int y = 0; y < img.rows; ++y) {
    bool o = img.at<cv::Vec3b>(y, tab_x) == orange;
    if (o && !in) ++runs;
    in = o;
  }
  EXPECT_EQ(runs, 15);
  EXPECT_THROW(attention_heatmap({}, catalog), std::invalid_argument);
}

}  // namespace
}  // namespace raygate::eval
