// The table across seeds: the "seeds" key, the cells' names per seed and --cell's syntax, and
// the writers' mean, spread and per-seed rows computed from given results.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "eval/seed_spread.hpp"
#include "eval/table.hpp"

namespace raygate::eval {
namespace {

Score score(int successes, int episodes, double low, double high) {
  return {episodes, successes, static_cast<double>(successes) / episodes, low, high};
}

CellResult cell(const std::string& algo, const std::string& model, const std::string& mode, uint64_t seed,
                Score mt, Score zsl, std::vector<double> curve) {
  CellResult c;
  c.algo = algo;
  c.model = model;
  c.mode = mode;
  c.seed = seed;
  c.mt = mt;
  c.zsl = zsl;
  c.curve = std::move(curve);
  return c;
}

// Two seeds of two cells on easy, DAgger GA at MT 0.8 and 0.9; the oracle at seed 1.
TableResult two_seed_table() {
  TableResult t;
  t.name = "seeds";
  t.eval_episodes = 100;
  t.modes = {"easy"};
  t.seeds = {1, 2};
  t.cells.push_back(cell("dagger", "ga", "easy", 1, score(80, 100, 0.71, 0.87), score(70, 100, 0.60, 0.78),
                         {0.5, 0.7}));
  t.cells.push_back(cell("dagger", "ga", "easy", 2, score(90, 100, 0.83, 0.94), score(74, 100, 0.65, 0.82),
                         {0.6, 0.9}));
  t.cells.push_back(cell("bc", "concat", "easy", 1, score(60, 100, 0.50, 0.69), score(50, 100, 0.40, 0.60),
                         {0.4, 0.6}));
  t.cells.push_back(cell("bc", "concat", "easy", 2, score(60, 100, 0.50, 0.69), score(54, 100, 0.44, 0.64),
                         {0.2, 0.6}));
  t.oracle.push_back({"easy", "direct", score(100, 100, 0.963, 1.0), score(99, 100, 0.945, 0.998), 1});
  return t;
}

std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

bool has_line(const std::string& text, const std::string& line) {
  const std::vector<std::string> lines = lines_of(text);
  return std::find(lines.begin(), lines.end(), line) != lines.end();
}

TEST(SeedSpreadTest, MeanSampleDeviationAndRange) {
  const SeedSpread two = spread_of({0.8, 0.9});
  EXPECT_EQ(two.seeds, 2);
  EXPECT_NEAR(two.mean, 0.85, 1e-12);
  EXPECT_NEAR(two.sd, 0.0707107, 1e-6) << "the sample deviation, n - 1: sqrt(0.005 + 0.005)";
  EXPECT_DOUBLE_EQ(two.min, 0.8);
  EXPECT_DOUBLE_EQ(two.max, 0.9);
  const SeedSpread three = spread_of({0.844, 0.96, 0.942});
  EXPECT_NEAR(three.mean, 0.915333, 1e-6);
  EXPECT_NEAR(three.sd, 0.0624286, 1e-6);  // sqrt((0.0050884 + 0.0019951 + 0.0007111) / 2)
  EXPECT_DOUBLE_EQ(three.min, 0.844);
  EXPECT_DOUBLE_EQ(three.max, 0.96);
  const SeedSpread one = spread_of({0.7});
  EXPECT_EQ(one.seeds, 1);
  EXPECT_DOUBLE_EQ(one.mean, 0.7);
  EXPECT_DOUBLE_EQ(one.sd, 0);
  EXPECT_EQ(spread_of({}).seeds, 0);
}

TEST(TableSeedsTest, MarkdownShowsTheMeanAndSpreadOverSeeds) {
  const std::string md = to_markdown(two_seed_table());
  EXPECT_TRUE(has_line(md, "| model | easy MT | easy ZSL | paper easy |")) << md;
  EXPECT_TRUE(has_line(md, "| BC Concat | 0.600 ± 0.000 (0.600-0.600) | 0.520 ± 0.028 (0.500-0.540) | 0.86 / 0.71 |"))
      << md;
  EXPECT_TRUE(has_line(md, "| DAgger GA | 0.850 ± 0.071 (0.800-0.900) | 0.720 ± 0.028 (0.700-0.740) | 0.94 / 0.85 |"))
      << md;
  EXPECT_TRUE(has_line(md, "| Oracle (direct, upper bound) | 1.00 [0.96, 1.00] | 0.99 [0.94, 1.00] | - |")) << md;
  EXPECT_NE(md.find("Each cell ran once per seed (1, 2)"), std::string::npos) << md;
  EXPECT_NE(md.find("sample standard deviation (n - 1"), std::string::npos) << md;
  EXPECT_NE(md.find("The oracle's row: at seed 1's maps"), std::string::npos) << md;
  // The checks compare the means: DAgger GA's 0.85 / 0.72 is below the paper's 0.94 / 0.85.
  EXPECT_NE(md.find("at least the paper's number: 0 of 4 cell splits (the mean over seeds)"), std::string::npos) << md;

  // The "GA above Concat in each mode at every seed", seed by seed: only with both rows of
  // each algorithm (here neither has its pair).
  EXPECT_EQ(md.find("seed by seed"), std::string::npos) << md;
  TableResult pairs = two_seed_table();
  for (int k : {0, 1}) {
    CellResult concat = pairs.cells[k];
    concat.model = "concat";
    concat.mt = score(k == 0 ? 85 : 95, 100, 0.8, 0.9);  // DAgger Concat: 0.85 at seed 1, 0.95 at seed 2
    concat.zsl = pairs.cells[k].zsl;
    concat.algo = "dagger";
    pairs.cells.push_back(concat);
    CellResult bc_ga = pairs.cells[k + 2];
    bc_ga.model = "ga";
    bc_ga.mt = score(k == 0 ? 70 : 50, 100, 0.6, 0.8);
    pairs.cells.push_back(bc_ga);
  }
  const std::string by_seed = to_markdown(pairs);
  // seed 1: GA (0.80 + 0.70 + 0.70 + 0.50) / 4 = 0.675 > Concat (0.85 + 0.70 + 0.60 + 0.50) / 4 = 0.6625;
  // seed 2: GA (0.90 + 0.74 + 0.50 + 0.54) / 4 = 0.670 <= Concat (0.95 + 0.74 + 0.60 + 0.54) / 4 = 0.7075.
  EXPECT_NE(by_seed.find("- GA vs Concat, easy, seed by seed (mean of the mode's splits): seed 1 0.675 > 0.662, "
                         "seed 2 0.670 <= 0.708; GA above at 1 of 2 seeds\n"),
            std::string::npos)
      << by_seed;

  // A cell with fewer seeds finished says how many; with one, no spread.
  TableResult t = two_seed_table();
  t.cells.pop_back();
  t.seeds = {1, 2, 3};
  const std::string partial = to_markdown(t);
  EXPECT_TRUE(has_line(partial, "| BC Concat | 0.600 (1 of 3 seeds) | 0.500 (1 of 3 seeds) | 0.86 / 0.71 |"))
      << partial;
  EXPECT_TRUE(has_line(partial, "| DAgger GA | 0.850 ± 0.071 (0.800-0.900; 2 of 3 seeds) | 0.720 ± 0.028 "
                                "(0.700-0.740; 2 of 3 seeds) | 0.94 / 0.85 |"))
      << partial;
}

TEST(TableSeedsTest, MarkdownOfOneSeedKeepsTheWilsonIntervals) {
  TableResult t = two_seed_table();
  t.seeds = {1};
  t.cells = {t.cells[0], t.cells[2]};
  const std::string md = to_markdown(t);
  EXPECT_TRUE(has_line(md, "| DAgger GA | 0.80 [0.71, 0.87] | 0.70 [0.60, 0.78] | 0.94 / 0.85 |")) << md;
  EXPECT_EQ(md.find("±"), std::string::npos) << md;
  EXPECT_EQ(md.find("per seed"), std::string::npos) << md;
  EXPECT_EQ(md.find("of 1 seeds"), std::string::npos) << md;
}

TEST(TableSeedsTest, SampledTablesSpreadTheGreedyScoresToo) {
  TableResult t = two_seed_table();
  t.actions = "sample";
  t.cells[0].greedy_mt = score(70, 100, 0.6, 0.78);
  t.cells[0].greedy_zsl = score(60, 100, 0.5, 0.69);
  t.cells[1].greedy_mt = score(90, 100, 0.83, 0.94);
  t.cells[1].greedy_zsl = score(60, 100, 0.5, 0.69);
  const std::string md = to_markdown(t);
  EXPECT_TRUE(has_line(md, "| DAgger GA (greedy) | 0.800 ± 0.141 (0.700-0.900) | 0.600 ± 0.000 (0.600-0.600) |"))
      << md;
  EXPECT_TRUE(has_line(md, "| BC Concat (greedy) | n/a | n/a |")) << md;
}

TEST(TableSeedsTest, CsvKeepsEverySeedAndTheMean) {
  const std::vector<std::string> lines = lines_of(to_csv(two_seed_table()));
  ASSERT_EQ(lines.size(), 1u + 4 + 2 + 4 + 2 + 2) << to_csv(two_seed_table());
  EXPECT_EQ(lines[0], "algo,model,mode,split,episodes,successes,accuracy,ci_low,ci_high,paper,actions,seed,seeds,sd,min,max");
  EXPECT_EQ(lines[1], "bc,concat,easy,mt,100,60,0.6000,0.5000,0.6900,0.86,greedy,1,1,,,");
  EXPECT_EQ(lines[3], "bc,concat,easy,mt,100,60,0.6000,0.5000,0.6900,0.86,greedy,2,1,,,");
  EXPECT_EQ(lines[7], "dagger,ga,easy,mt,100,80,0.8000,0.7100,0.8700,0.94,greedy,1,1,,,");
  EXPECT_EQ(lines[9], "dagger,ga,easy,mt,100,90,0.9000,0.8300,0.9400,0.94,greedy,2,1,,,");
  EXPECT_EQ(lines[11], "dagger,ga,easy,mt,200,170,0.8500,,,0.94,greedy,mean,2,0.0707,0.8000,0.9000");
  EXPECT_EQ(lines[12], "dagger,ga,easy,zsl,200,144,0.7200,,,0.85,greedy,mean,2,0.0283,0.7000,0.7400");
  EXPECT_EQ(lines[13], "oracle,direct,easy,mt,100,100,1.0000,0.9630,1.0000,,,1,1,,,");
}

TEST(TableSeedsTest, JsonKeepsEverySeedAndTheAggregate) {
  const nlohmann::json j = to_json(two_seed_table());
  EXPECT_EQ(j["seeds"], nlohmann::json({1, 2}));
  ASSERT_EQ(j["cells"].size(), 4u);
  EXPECT_EQ(cell_from_json(j["cells"][1]).seed, 2u);
  EXPECT_DOUBLE_EQ(cell_from_json(j["cells"][1]).mt.low, 0.83);
  ASSERT_EQ(j["aggregate"].size(), 2u);
  const nlohmann::json& ga = j["aggregate"][1];
  EXPECT_EQ(ga["algo"], "dagger");
  EXPECT_EQ(ga["seeds"], nlohmann::json({1, 2}));
  EXPECT_NEAR(ga["mt"]["mean"].get<double>(), 0.85, 1e-12);
  EXPECT_NEAR(ga["mt"]["sd"].get<double>(), 0.0707107, 1e-6);
  EXPECT_DOUBLE_EQ(ga["mt"]["min"].get<double>(), 0.8);
  EXPECT_DOUBLE_EQ(ga["mt"]["max"].get<double>(), 0.9);
  EXPECT_DOUBLE_EQ(ga["paper"]["mt"].get<double>(), 0.94);
  EXPECT_FALSE(ga.contains("greedy_mt"));
  EXPECT_EQ(j["oracle"][0]["seed"], 1);
}

TEST(TableSeedsTest, CurvePanelsShowTheMeanPerRoundWithAMinMaxBand) {
  TableResult t = two_seed_table();
  t.modes = {"easy", "hard"};
  t.cells.push_back(cell("dagger", "ga", "hard", 1, score(30, 100, 0.2, 0.4), score(20, 100, 0.1, 0.3), {0.1, 0.3}));
  const std::vector<CurvePanel> panels = curve_panels(t);
  ASSERT_EQ(panels.size(), 2u) << "one panel per mode";
  EXPECT_NE(panels[0].options.title.find("easy: mean of 2 seeds, band min-max"), std::string::npos)
      << panels[0].options.title;
  ASSERT_EQ(panels[0].series.size(), 2u);
  const Series& ga = panels[0].series[1];
  EXPECT_EQ(ga.label, "DAgger GA");
  EXPECT_EQ(ga.x, (std::vector<double>{1, 2}));
  EXPECT_NEAR(ga.y[0], 0.55, 1e-12);
  EXPECT_NEAR(ga.y[1], 0.8, 1e-12);
  EXPECT_EQ(ga.low, (std::vector<double>{0.5, 0.7}));
  EXPECT_EQ(ga.high, (std::vector<double>{0.6, 0.9}));
  EXPECT_EQ(panels[0].series[0].colour, 0);
  EXPECT_EQ(ga.colour, 1) << "DAgger GA's colour: its row's in the table (BC Concat, DAgger GA), in every panel";
  ASSERT_EQ(panels[1].series.size(), 1u);
  EXPECT_EQ(panels[1].series[0].colour, 1);
  EXPECT_EQ(panels[1].series[0].y, (std::vector<double>{0.1, 0.3}));
  // The figure: the panels side by side, each band shaded in its series' colour.
  cv::Mat img = plot_lines(panels[0].series, panels[0].options);
  EXPECT_EQ(img.cols, 640);
  Series no_band = ga;
  no_band.low.clear();
  no_band.high.clear();
  const cv::Mat banded = plot_lines({ga}, panels[0].options), bare = plot_lines({no_band}, panels[0].options);
  EXPECT_GT(cv::norm(banded, bare, cv::NORM_L1), 1000.0) << "the band is drawn";
  Series bad = ga;
  bad.low.pop_back();
  EXPECT_THROW(plot_lines({bad}, panels[0].options), std::invalid_argument);
  // One seed: the curve itself, no band.
  t.seeds = {1};
  t.cells = {t.cells[0]};
  t.modes = {"easy"};
  const std::vector<CurvePanel> one = curve_panels(t);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].options.width, 900);
  EXPECT_EQ(one[0].series[0].y, (std::vector<double>{0.5, 0.7}));
  EXPECT_TRUE(one[0].series[0].low.empty());
}

// A preset across seeds: each cell once per seed, named apart at the seeds other than "seed".
TEST(TableSeedsTest, EveryCellRunsOncePerSeed) {
  const ExperimentConfig c =
      ExperimentConfig::from_json({{"name", "two"}, {"seed", 4}, {"seeds", {4, 5}}, {"algos", {"bc", "dagger"}},
                                   {"models", {"ga"}}, {"modes", {"easy"}}});
  EXPECT_EQ(c.cell_seeds(), (std::vector<uint64_t>{4, 5}));
  EXPECT_EQ(cell_names(c),
            (std::vector<std::string>{"bc-ga-easy", "dagger-ga-easy", "bc-ga-easy-s5", "dagger-ga-easy-s5"}));
  // Each seed's run and evaluation: that seed; the preset's seed keeps its cell's options as before.
  const ExperimentConfig at5 = c.at_seed(5);
  EXPECT_EQ(cell_options(at5, "bc", "ga", "easy", "run", 1, false).seed, 5u);
  EXPECT_EQ(cell_options(c.at_seed(4), "bc", "ga", "easy", "run", 1, false).to_json(),
            cell_options(ExperimentConfig::from_json({{"name", "two"}, {"seed", 4}, {"models", {"ga"}}}), "bc", "ga",
                         "easy", "run", 1, false)
                .to_json());
  EXPECT_EQ(c.to_json()["seeds"], nlohmann::json({4, 5}));
  EXPECT_EQ(ExperimentConfig::from_json(c.to_json()).seeds, c.seeds);
  EXPECT_FALSE(ExperimentConfig::from_json({{"seed", 3}}).to_json().contains("seeds")) << "one seed: as before";
  EXPECT_EQ(ExperimentConfig::from_json({{"seed", 3}}).cell_seeds(), std::vector<uint64_t>{3});
  // Without "seed", the default 1 keeps the plain names.
  EXPECT_EQ(cell_names(ExperimentConfig::from_json({{"seeds", {2, 1}}, {"algos", {"bc"}}, {"models", {"ga"}}})),
            (std::vector<std::string>{"bc-ga-easy-s2", "bc-ga-easy"}));

  // --cell: a folder name, or the preset's seed spelled out.
  EXPECT_EQ(cell_folder(c, "bc-ga-easy-s5"), "bc-ga-easy-s5");
  EXPECT_EQ(cell_folder(c, "bc-ga-easy"), "bc-ga-easy");
  EXPECT_EQ(cell_folder(c, "bc-ga-easy-s4"), "bc-ga-easy");
  for (const char* bad : {"bc-ga-easy-s6", "bc-ga-easy-s", "bc-concat-easy-s5", "bc-ga-easy-s05"})
    EXPECT_THROW(cell_folder(c, bad), std::invalid_argument) << bad;
  TableRunOptions o;
  o.config = c;
  o.only_cells = {"dagger-ga-easy-s5"};
  EXPECT_TRUE(o.may_train("dagger-ga-easy-s5"));
  EXPECT_FALSE(o.may_train("dagger-ga-easy"));
  EXPECT_FALSE(o.may_train("bc-ga-easy-s5"));
  o.only_cells = {"dagger-ga-easy-s4"};
  EXPECT_TRUE(o.may_train("dagger-ga-easy"));
}

// A bad "seeds" is refused with one line naming the key.
TEST(TableSeedsTest, BadSeedsAreRefusedByName) {
  const std::vector<nlohmann::json> bad = {nlohmann::json::array(), {1, 2, 1}, {1, 2.5}, {1, -2}, {"one"},
                                           3, {4294967296}};
  for (const nlohmann::json& seeds : bad) {
    try {
      ExperimentConfig::from_json({{"seeds", seeds}});
      ADD_FAILURE() << seeds.dump() << " was accepted";
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("seeds"), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  }
  try {
    ExperimentConfig::from_json({{"seeds", {1, 2, 1}}});
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("seeds lists 1 twice"), std::string::npos) << e.what();
  }
  try {
    ExperimentConfig::from_json({{"seeds", {1, -2}}});
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("seeds must be a whole number in range, got -2"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace raygate::eval
