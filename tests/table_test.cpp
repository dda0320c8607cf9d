// The accuracy table's writers (Markdown in the paper's layout with intervals and the
// paper's numbers, CSV, JSON, the learning-curve PNG) and the experiment presets.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>
#include <tuple>

#include <opencv2/imgcodecs.hpp>

#include "eval/plot.hpp"
#include "eval/table.hpp"
#include "tests/reliability_process.hpp"
#include "train/nn/gemm.hpp"

namespace raygate::eval {
namespace {

namespace fs = std::filesystem;

Score score(int successes, int episodes, double low, double high) {
  return {episodes, successes, static_cast<double>(successes) / episodes, low, high};
}

TableResult sample_table() {
  TableResult t;
  t.name = "unit";
  t.command = "raygate table --config unit.json --out results";
  t.eval_episodes = 100;
  t.modes = {"easy"};
  // Inserted out of the paper's order: the writers must sort rows.
  t.cells.push_back({"dagger", "ga", "easy", score(96, 100, 0.9016, 0.9843), score(88, 100, 0.8018, 0.9282),
                     {0.5, 0.8, 0.9, 0.96}, 120, "cells/dagger-ga-easy", {}, {}, "", 0, ""});
  t.cells.push_back({"bc", "concat", "easy", score(80, 100, 0.7112, 0.8666), score(60, 100, 0.5020, 0.6906),
                     {0.4, 0.6, 0.7, 0.8}, 100, "cells/bc-concat-easy", {}, {}, "", 0, ""});
  t.oracle.push_back({"easy", "direct", score(100, 100, 0.9630, 1.0), score(100, 100, 0.9630, 1.0)});
  return t;
}

std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

TEST(TableTest, PaperNumbersMatchTable1) {
  auto p = paper_number("dagger", "ga", "easy");
  ASSERT_TRUE(p);
  EXPECT_DOUBLE_EQ(p->mt, 0.94);
  EXPECT_DOUBLE_EQ(p->zsl, 0.85);
  EXPECT_DOUBLE_EQ(paper_number("bc", "concat", "hard")->zsl, 0.15);
  EXPECT_DOUBLE_EQ(paper_number("bc", "ga", "medium")->mt, 0.30);
  EXPECT_FALSE(paper_number("a3c", "ga", "easy"));
  EXPECT_FALSE(paper_number("bc", "ga", "extreme"));
  EXPECT_EQ(row_name("dagger", "concat"), "DAgger Concat");
}

TEST(TableTest, MarkdownHasThePaperLayout) {
  std::string md = to_markdown(sample_table());
  std::vector<std::string> lines = lines_of(md);
  auto header = std::find_if(lines.begin(), lines.end(), [](const std::string& l) { return l.rfind("| model |", 0) == 0; });
  ASSERT_NE(header, lines.end());
  EXPECT_EQ(*header, "| model | easy MT | easy ZSL | paper easy |");
  EXPECT_EQ(*(header + 1), "|---|---|---|---|");
  // Paper order (BC before DAgger), our number with its interval, the paper's beside it.
  EXPECT_EQ(*(header + 2), "| BC Concat | 0.80 [0.71, 0.87] | 0.60 [0.50, 0.69] | 0.86 / 0.71 |");
  EXPECT_EQ(*(header + 3), "| DAgger GA | 0.96 [0.90, 0.98] | 0.88 [0.80, 0.93] | 0.94 / 0.85 |");
  EXPECT_EQ(*(header + 4), "| Oracle (direct, upper bound) | 1.00 [0.96, 1.00] | 1.00 [0.96, 1.00] | - |");
  EXPECT_NE(md.find("Command: `raygate table --config unit.json --out results`"), std::string::npos);
  EXPECT_NE(md.find("at least the paper's number: 2 of 4 cell splits"), std::string::npos);
}

TEST(TableTest, MarkdownCoversSeveralModes) {
  TableResult t = sample_table();
  t.modes = {"easy", "hard"};
  t.cells.push_back({"dagger", "ga", "hard", score(30, 100, 0.2, 0.4), score(25, 100, 0.2, 0.3), {}, 0, "", {}, {}, "", 0, ""});
  t.cells.push_back({"dagger", "concat", "hard", score(20, 100, 0.1, 0.3), score(10, 100, 0.05, 0.2), {}, 0, "", {}, {}, "", 0, ""});
  std::string md = to_markdown(t);
  EXPECT_NE(md.find("| model | easy MT | easy ZSL | paper easy | hard MT | hard ZSL | paper hard |"), std::string::npos);
  // A missing cell prints "-"; the paper's number is still there.
  EXPECT_NE(md.find("| BC Concat | 0.80 [0.71, 0.87] | 0.60 [0.50, 0.69] | 0.86 / 0.71 | - | - | 0.20 / 0.15 |"),
            std::string::npos);
  EXPECT_NE(md.find("| DAgger Concat | - | - | 0.92 / 0.73 | 0.20 [0.10, 0.30] | 0.10 [0.05, 0.20] | 0.19 / 0.13 |"),
            std::string::npos);
  EXPECT_NE(md.find("DAgger GA vs Concat, hard: MT 0.300 > 0.200, ZSL 0.250 > 0.100"), std::string::npos);
  // A near tie shows the digit that decides it.
  t.cells.push_back({"bc", "ga", "hard", score(465, 500, 0.9, 0.95), score(464, 500, 0.9, 0.95), {}, 0, "", {}, {}, "", 0, ""});
  t.cells.push_back({"bc", "concat", "hard", score(464, 500, 0.9, 0.95), score(465, 500, 0.9, 0.95), {}, 0, "", {}, {}, "", 0, ""});
  EXPECT_NE(to_markdown(t).find("BC GA vs Concat, hard: MT 0.930 > 0.928, ZSL 0.928 <= 0.930"), std::string::npos)
      << to_markdown(t);
  // With both algorithms in a mode, the mode's mean over its four splits as well (not for easy,
  // which has no pair here).
  EXPECT_NE(to_markdown(t).find("- GA vs Concat, hard, mean of its 4 splits: 0.602 > 0.5"), std::string::npos)
      << to_markdown(t);
  EXPECT_EQ(to_markdown(t).find("GA vs Concat, easy"), std::string::npos) << to_markdown(t);
  // An oracle row of one variant per mode names each, in column order.
  t.oracle.push_back({"hard", "scan", score(100, 100, 0.9630, 1.0), score(99, 100, 0.9455, 0.9982)});
  EXPECT_NE(to_markdown(t).find("| Oracle (direct / scan, upper bound) | 1.00 [0.96, 1.00] | 1.00 [0.96, 1.00] | - | "
                                "1.00 [0.96, 1.00] | 0.99 [0.95, 1.00] | - |"),
            std::string::npos)
      << to_markdown(t);
}

TEST(TableTest, CsvHasOneRowPerCellAndSplit) {
  std::vector<std::string> lines = lines_of(to_csv(sample_table()));
  ASSERT_EQ(lines.size(), 7u);
  EXPECT_EQ(lines[0], "algo,model,mode,split,episodes,successes,accuracy,ci_low,ci_high,paper,actions");
  EXPECT_EQ(lines[1], "bc,concat,easy,mt,100,80,0.8000,0.7112,0.8666,0.86,greedy");
  EXPECT_EQ(lines[2], "bc,concat,easy,zsl,100,60,0.6000,0.5020,0.6906,0.71,greedy");
  EXPECT_EQ(lines[3], "dagger,ga,easy,mt,100,96,0.9600,0.9016,0.9843,0.94,greedy");
  EXPECT_EQ(lines[5], "oracle,direct,easy,mt,100,100,1.0000,0.9630,1.0000,,");
}

// A table of sampled policies: the first table and the checks use the sampled scores, a
// second table the same networks acting greedily; CSV and JSON carry both.
TableResult sampled_table() {
  TableResult t = sample_table();
  t.actions = "sample";
  t.cells[0].greedy_mt = score(90, 100, 0.8256, 0.9448);
  t.cells[0].greedy_zsl = score(70, 100, 0.6042, 0.7810);
  t.cells[1].greedy_mt = score(75, 100, 0.6557, 0.8242);
  t.cells[1].greedy_zsl = score(55, 100, 0.4524, 0.6438);
  return t;
}

TEST(TableTest, SampledTablesShowTheGreedyScoresToo) {
  const TableResult t = sampled_table();
  std::vector<std::string> lines = lines_of(to_markdown(t));
  auto has = [&](const std::string& l) { return std::find(lines.begin(), lines.end(), l) != lines.end(); };
  EXPECT_TRUE(has("| DAgger GA | 0.96 [0.90, 0.98] | 0.88 [0.80, 0.93] | 0.94 / 0.85 |"));
  EXPECT_TRUE(has("| model | easy MT | easy ZSL |"));
  EXPECT_TRUE(has("| BC Concat (greedy) | 0.75 [0.66, 0.82] | 0.55 [0.45, 0.64] |"));
  EXPECT_TRUE(has("| DAgger GA (greedy) | 0.90 [0.83, 0.94] | 0.70 [0.60, 0.78] |"));
  EXPECT_NE(to_markdown(t).find("act by sampling"), std::string::npos);
  EXPECT_NE(to_markdown(t).find("at least the paper's number: 2 of 4 cell splits"), std::string::npos);
  EXPECT_EQ(to_markdown(sample_table()).find("(greedy) |"), std::string::npos);

  lines = lines_of(to_csv(t));
  ASSERT_EQ(lines.size(), 11u);
  EXPECT_EQ(lines[1], "bc,concat,easy,mt,100,80,0.8000,0.7112,0.8666,0.86,sample");
  EXPECT_EQ(lines[3], "bc,concat,easy,mt,100,75,0.7500,0.6557,0.8242,0.86,greedy");
  EXPECT_EQ(lines[8], "dagger,ga,easy,zsl,100,70,0.7000,0.6042,0.7810,0.85,greedy");

  nlohmann::json j = to_json(t);
  EXPECT_EQ(j["actions"], "sample");
  CellResult c = cell_from_json(j["cells"][0]);
  EXPECT_EQ(c.mt.successes, 96);
  EXPECT_EQ(c.greedy_mt.successes, 90);
  EXPECT_EQ(c.greedy_zsl.successes, 70);
  EXPECT_FALSE(to_json(sample_table())["cells"][0].contains("greedy_mt"));
  EXPECT_EQ(cell_from_json(to_json(sample_table())["cells"][0]).greedy_mt.episodes, 0);
}

TEST(TableTest, JsonRoundTripsCells) {
  nlohmann::json j = to_json(sample_table());
  ASSERT_EQ(j["cells"].size(), 2u);
  CellResult c = cell_from_json(j["cells"][0]);
  EXPECT_EQ(c.algo, "dagger");
  EXPECT_EQ(c.mt.successes, 96);
  EXPECT_DOUBLE_EQ(c.mt.low, 0.9016);
  EXPECT_EQ(c.curve.size(), 4u);
  EXPECT_DOUBLE_EQ(j["cells"][0]["paper"]["zsl"].get<double>(), 0.85);
  EXPECT_EQ(j["oracle"][0]["mt"]["accuracy"].get<double>(), 1.0);
  EXPECT_FALSE(j["cells"][0].contains("ran")) << "cells of earlier versions record no run";
  TableResult t = sample_table();
  t.cells[0].gemm = "eigen";
  t.cells[0].threads = 1;
  t.cells[0].finished = "2026-12-18T05:40Z";
  c = cell_from_json(to_json(t)["cells"][0]);
  EXPECT_EQ(c.gemm, "eigen");
  EXPECT_EQ(c.threads, 1);
  EXPECT_EQ(c.finished, "2026-12-18T05:40Z");
  EXPECT_NE(to_markdown(t).find("\nTrained with GEMM kernel eigen at 1 thread (1 cell).\n"), std::string::npos);
}

TEST(TableTest, WritesAllFourFiles) {
  const ScratchDir scratch("table");
  const fs::path dir = scratch.path();
  write_table(dir.string(), sample_table());
  for (const char* f : {"accuracy.md", "accuracy.csv", "accuracy.json", "learning_curve.png"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  cv::Mat png = cv::imread((dir / "learning_curve.png").string());
  EXPECT_EQ(png.cols, 900);
  EXPECT_EQ(png.rows, 560);
  std::ifstream md(dir / "accuracy.md");
  std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, to_markdown(sample_table()));
  for (auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos);
}

TEST(PlotTest, DrawsSeriesInTheirColours) {
  Series a{"a", {1, 2, 3, 4}, {0.2, 0.4, 0.6, 0.8}};
  Series b{"b", {1, 2, 3, 4}, {0.9, 0.9, 0.9, 0.9}};
  PlotOptions o;
  cv::Mat img = plot_lines({a, b}, o);
  ASSERT_EQ(img.size(), cv::Size(900, 560));
  auto count = [&](cv::Vec3b c) {
    int n = 0;
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x) n += img.at<cv::Vec3b>(y, x) == c;
    return n;
  };
  EXPECT_GT(count({180, 119, 31}), 200);  // series a: the palette's first colour
  EXPECT_GT(count({14, 127, 255}), 200);  // series b: the second
  // A chosen colour overrides the position's: b drawn in a's colour leaves none of the second.
  b.colour = 0;
  img = plot_lines({a, b}, o);
  EXPECT_GT(count({180, 119, 31}), 400);
  EXPECT_EQ(count({14, 127, 255}), 0);
  EXPECT_THROW(plot_lines({Series{"bad", {1, 2}, {1}}}, o), std::invalid_argument);
  std::vector<double> ticks = nice_ticks(0, 1, 5);
  EXPECT_EQ(ticks.size(), 6u);
  EXPECT_DOUBLE_EQ(ticks[1], 0.2);
  EXPECT_EQ(nice_ticks(1, 4, 8), (std::vector<double>{1, 1.5, 2, 2.5, 3, 3.5, 4}));
}

TEST(ExperimentConfigTest, PresetsParseAndBadKeysFail) {
  for (const char* name : {"small", "full"}) {
    ExperimentConfig c = ExperimentConfig::load(std::string(RAYGATE_SOURCE_DIR) + "/data/experiments/" + name + ".json");
    EXPECT_EQ(c.name, name);
    EXPECT_EQ(c.algos.size(), 2u);
    EXPECT_EQ(c.models.size(), 2u);
  }
  // The small preset's cells are the full preset's easy cells with half the epochs (the
  // full table's easy column trains twice as long), option for option otherwise.
  const std::string dir = std::string(RAYGATE_SOURCE_DIR) + "/data/experiments/";
  const ExperimentConfig small = ExperimentConfig::load(dir + "small.json");
  const ExperimentConfig full = ExperimentConfig::load(dir + "full.json");
  EXPECT_EQ(small.modes, std::vector<std::string>{"easy"});
  EXPECT_EQ(full.modes, (std::vector<std::string>{"easy", "medium", "hard"}));
  for (const char* algo : {"bc", "dagger"})
    for (const char* model : {"concat", "ga"}) {
      const train::DaggerOptions small_cell = cell_options(small, algo, model, "easy", "run", 1, false);
      train::DaggerOptions full_cell = cell_options(full, algo, model, "easy", "run", 1, false);
      EXPECT_EQ(full_cell.train.epochs, 2 * small_cell.train.epochs) << algo << " " << model;
      full_cell.train.epochs = small_cell.train.epochs;
      EXPECT_EQ(small_cell.to_json(), full_cell.to_json()) << algo << " " << model;
    }
  EXPECT_EQ(small.eval_episodes, full.eval_episodes);
  EXPECT_EQ(small.seed, full.seed);
  EXPECT_EQ(small.curve_eval_episodes, full.curve_eval_episodes);
  EXPECT_EQ(small.actions, full.actions);
  EXPECT_EQ(small.env.to_json(), full.env.to_json());
  EXPECT_TRUE(small.train.for_mode("easy").drop_repeats);
  EXPECT_FALSE(full.train.for_mode("medium").drop_repeats);
  EXPECT_FALSE(full.train.for_mode("hard").drop_repeats);
  // The small preset's settings are the defaults: a preset without those keys gets them.
  EXPECT_EQ(small.train.for_mode("easy"), train::TrainConfig());

  EXPECT_THROW(ExperimentConfig::from_json({{"rounds", 0}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"modes", {"easy", "extreme"}}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"epoch", 3}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"lr", -1}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"mirror", "yes"}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"mirror", true}, {"oracle", "scan"}}), std::invalid_argument);
  EXPECT_FALSE(ExperimentConfig::from_json({{"mirror", false}}).train.for_mode("easy").mirror);
  const train::TrainConfig defaults = ExperimentConfig::from_json(nlohmann::json::object()).train.for_mode("easy");
  EXPECT_EQ(defaults, train::TrainConfig()) << "a preset without training keys trains with the defaults";
  EXPECT_EQ(ExperimentConfig::from_json({{"relabel", 0.25}}).train.for_mode("easy").relabel, 0.25);
  EXPECT_THROW(ExperimentConfig::from_json({{"relabel", 1.5}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"relabel", "half"}}), std::invalid_argument);
  EXPECT_EQ(ExperimentConfig::from_json({{"frame_instructions", 2}}).train.for_mode("easy").frame_instructions, 2);
  EXPECT_THROW(ExperimentConfig::from_json({{"frame_instructions", 0}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"frame_instructions", 2.5}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"batch", 4294967304.0}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"batch", 4294967304}}), std::invalid_argument) << "never wrapped to 8";
  EXPECT_EQ(cell_options(ExperimentConfig::from_json({{"frame_instructions", 2}}), "dagger", "ga", "easy", "run", 2,
                         false).train.frame_instructions,
            2);
  EXPECT_EQ(cell_options(ExperimentConfig::from_json({{"loss", "huber"}}), "bc", "ga", "easy", "run", 2, false).train.loss,
            train::LossKind::huber);
  // Settings removed for want of a measured gain are refused by name.
  for (const char* removed : {"lr_end", "relabel_draw", "previous_action", "learner_actions", "momentum", "centered"}) {
    try {
      ExperimentConfig::from_json({{removed, 1}});
      ADD_FAILURE() << removed << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(removed), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("no longer"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(ExperimentConfig::from_json(nlohmann::json::object()).actions, "sample");
  EXPECT_EQ(ExperimentConfig::from_json({{"actions", "greedy"}}).actions, "greedy");
  EXPECT_THROW(ExperimentConfig::from_json({{"actions", "random"}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"actions", true}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::load("/nonexistent/x.json"), std::runtime_error);

  // Each mode its own oracle and mirror; one value where all modes agree.
  const nlohmann::json by_mode = {{"modes", {"easy", "hard"}},
                                  {"oracle", {{"easy", "direct"}, {"hard", "scan"}}},
                                  {"mirror", {{"easy", true}, {"hard", false}}}};
  ExperimentConfig m = ExperimentConfig::from_json(by_mode);
  EXPECT_EQ(m.oracle.for_mode("easy"), "direct");
  EXPECT_EQ(m.oracle.for_mode("hard"), "scan");
  EXPECT_TRUE(m.train.for_mode("easy").mirror);
  EXPECT_FALSE(m.train.for_mode("hard").mirror);
  EXPECT_EQ(m.to_json()["oracle"], by_mode["oracle"]);
  EXPECT_EQ(m.to_json()["mirror"], by_mode["mirror"]);
  EXPECT_EQ(ExperimentConfig::from_json(m.to_json()).to_json(), m.to_json());
  m.modes = {"easy"};
  EXPECT_EQ(m.to_json()["oracle"], "direct");
  EXPECT_EQ(m.to_json()["mirror"], true);
  EXPECT_EQ(ExperimentConfig::from_json({{"oracle", "scan"}, {"mirror", false}}).oracle.for_mode("easy"), "scan");
  EXPECT_THROW(ExperimentConfig::from_json({{"oracle", "scan"}}), std::invalid_argument)
      << "mirroring is on by default, and the scan oracle's labels are not mirror-symmetric";
  nlohmann::json bad = by_mode;
  bad["oracle"] = {{"easy", "direct"}};  // hard names no variant
  EXPECT_THROW(ExperimentConfig::from_json(bad), std::invalid_argument);
  bad["oracle"] = {{"easy", "direct"}, {"hard", "scan"}, {"medium", "scan"}};  // medium is not in modes
  EXPECT_THROW(ExperimentConfig::from_json(bad), std::invalid_argument);
  bad["oracle"] = {{"easy", "direct"}, {"hard", "guess"}};
  EXPECT_THROW(ExperimentConfig::from_json(bad), std::invalid_argument);
  bad = by_mode;
  bad["mirror"] = true;  // the hard cells would mirror scan labels
  EXPECT_THROW(ExperimentConfig::from_json(bad), std::invalid_argument);
  bad["mirror"] = {{"easy", true}, {"hard", "no"}};
  EXPECT_THROW(ExperimentConfig::from_json(bad), std::invalid_argument);

  // drop_repeats per mode, as mirror; the run of each cell gets its mode's value.
  nlohmann::json repeats = by_mode;
  repeats["drop_repeats"] = {{"easy", true}, {"hard", false}};
  const ExperimentConfig r = ExperimentConfig::from_json(repeats);
  EXPECT_TRUE(r.train.for_mode("easy").drop_repeats);
  EXPECT_FALSE(r.train.for_mode("hard").drop_repeats);
  EXPECT_EQ(r.to_json()["drop_repeats"], repeats["drop_repeats"]);
  EXPECT_EQ(ExperimentConfig::from_json(r.to_json()).to_json(), r.to_json());
  EXPECT_TRUE(ExperimentConfig::from_json(nlohmann::json::object()).train.for_mode("easy").drop_repeats);
  EXPECT_FALSE(ExperimentConfig::from_json({{"drop_repeats", false}}).train.for_mode("easy").drop_repeats);
  repeats["drop_repeats"] = {{"easy", true}};  // hard names no value
  EXPECT_THROW(ExperimentConfig::from_json(repeats), std::invalid_argument);
  repeats["drop_repeats"] = {{"easy", true}, {"hard", 0}};
  EXPECT_THROW(ExperimentConfig::from_json(repeats), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"drop_repeats", "yes"}}), std::invalid_argument);
  // episodes_per_round per mode, a whole number of at least 1 for each.
  nlohmann::json episodes = by_mode;
  episodes["episodes_per_round"] = {{"easy", 100}, {"hard", 400}};
  const ExperimentConfig e = ExperimentConfig::from_json(episodes);
  EXPECT_EQ(e.episodes_per_round.for_mode("easy"), 100);
  EXPECT_EQ(e.episodes_per_round.for_mode("hard"), 400);
  EXPECT_EQ(e.to_json()["episodes_per_round"], episodes["episodes_per_round"]);
  EXPECT_EQ(cell_options(e, "bc", "concat", "hard", "run", 1, false).episodes_per_round, 400);
  EXPECT_EQ(cell_options(e, "bc", "concat", "easy", "run", 1, false).episodes_per_round, 100);
  EXPECT_EQ(ExperimentConfig::from_json({{"episodes_per_round", 7}}).episodes_per_round.for_mode("medium"), 7);
  // epochs too: e.g. medium with four times the episodes at fewer epochs.
  episodes["epochs"] = {{"easy", 15}, {"hard", 4}};
  const ExperimentConfig ep = ExperimentConfig::from_json(episodes);
  EXPECT_EQ(ep.train.for_mode("easy").epochs, 15);
  EXPECT_EQ(ep.train.for_mode("hard").epochs, 4);
  EXPECT_EQ(ep.to_json()["epochs"], episodes["epochs"]);
  EXPECT_EQ(cell_options(ep, "dagger", "ga", "hard", "run", 1, false).train.epochs, 4);
  EXPECT_EQ(ExperimentConfig::from_json({{"epochs", 3}}).train.for_mode("hard").epochs, 3);
  episodes["epochs"] = {{"easy", 15}, {"hard", -1}};
  try {  // the error names the mode whose value is wrong
    ExperimentConfig::from_json(episodes);
    ADD_FAILURE() << "epochs -1 for hard was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("epochs must be in [0, 100000], got -1 (hard)"), std::string::npos) << e.what();
  }
  episodes["epochs"] = {{"easy", 15}};
  EXPECT_THROW(ExperimentConfig::from_json(episodes), std::invalid_argument);
  episodes.erase("epochs");
  // rounds too: a mode whose curves still rise gets more rounds, the others keep their cells.
  episodes["rounds"] = {{"easy", 4}, {"hard", 6}};
  const ExperimentConfig rd = ExperimentConfig::from_json(episodes);
  EXPECT_EQ(rd.to_json()["rounds"], episodes["rounds"]);
  EXPECT_EQ(cell_options(rd, "dagger", "ga", "hard", "run", 1, false).rounds, 6);
  EXPECT_EQ(cell_options(rd, "bc", "ga", "easy", "run", 1, false).rounds, 4);
  EXPECT_EQ(ExperimentConfig::from_json({{"rounds", 3}}).to_json()["rounds"], 3);  // one value stays one value
  episodes["rounds"] = {{"easy", 4}, {"hard", 0}};
  try {
    ExperimentConfig::from_json(episodes);
    ADD_FAILURE() << "rounds 0 for hard was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rounds must be at least 1, not 0 (hard)"), std::string::npos) << e.what();
  }
  episodes.erase("rounds");
  // oracle_margin per mode reaches the mode's runs (and only theirs) through their EnvConfig.
  const nlohmann::json no_margin = episodes;
  episodes["oracle_margin"] = {{"easy", 8}, {"hard", 24}};
  const ExperimentConfig om = ExperimentConfig::from_json(episodes);
  EXPECT_EQ(om.to_json()["oracle_margin"], episodes["oracle_margin"]);
  EXPECT_EQ(cell_options(om, "dagger", "ga", "hard", "run", 1, false).env.oracle_margin, 24);
  EXPECT_EQ(cell_options(om, "dagger", "ga", "easy", "run", 1, false).to_json(),
            cell_options(ExperimentConfig::from_json(no_margin), "dagger", "ga", "easy", "run", 1, false).to_json())
      << "a mode at the default margin keeps its cells";
  episodes["oracle_margin"] = {{"easy", 8}, {"hard", -2}};
  try {
    ExperimentConfig::from_json(episodes);
    ADD_FAILURE() << "oracle_margin -2 for hard was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("oracle_margin must be in [0, room_size/4) (hard)"), std::string::npos)
        << e.what();
  }
  episodes.erase("oracle_margin");
  EXPECT_THROW(ExperimentConfig::from_json({{"env", {{"oracle_margin", 24}}}}), std::invalid_argument)
      << "a margin in env would be overridden by the per-mode key's 8";
  for (const nlohmann::json& bad_value : {nlohmann::json(0), nlohmann::json(2.5), nlohmann::json("400")}) {
    episodes["episodes_per_round"] = {{"easy", 100}, {"hard", bad_value}};
    EXPECT_THROW(ExperimentConfig::from_json(episodes), std::invalid_argument) << bad_value;
  }
  // Each cell's run gets its own mode's values.
  const train::DaggerOptions easy = cell_options(r, "dagger", "ga", "easy", "run", 2, false);
  const train::DaggerOptions hard = cell_options(r, "dagger", "ga", "hard", "run", 2, false);
  EXPECT_EQ(easy.oracle, "direct");
  EXPECT_TRUE(easy.train.mirror);
  EXPECT_TRUE(easy.train.drop_repeats);
  EXPECT_EQ(hard.oracle, "scan");
  EXPECT_FALSE(hard.train.mirror);
  EXPECT_FALSE(hard.train.drop_repeats);
  EXPECT_EQ(hard.mode, Mode::Hard);
  EXPECT_EQ(hard.algo, train::ImitationAlgo::dagger);
  ExperimentConfig c = ExperimentConfig::from_json({{"env", {{"width", 75}, {"height", 42}}}, {"rounds", 2}});
  EXPECT_EQ(c.env.width, 75);
  EXPECT_EQ(c.rounds.for_mode("easy"), 2);
  EXPECT_EQ(ExperimentConfig::from_json(c.to_json()).to_json(), c.to_json());
}

}  // namespace
}  // namespace raygate::eval

namespace raygate::eval {
namespace {

std::string slurp(const fs::path& p) { return reliability::read_text(p.string()); }

// Runs a shell command, its output kept in dir/TAG.out and dir/TAG.err: (exit status, stdout, stderr).
std::tuple<int, std::string, std::string> run_command(const fs::path& dir, const std::string& tag,
                                                      const std::string& command) {
  const fs::path out = dir / (tag + ".out"), err = dir / (tag + ".err");
  const int status = std::system((command + " >" + out.string() + " 2>" + err.string()).c_str());
  return std::make_tuple(WEXITSTATUS(status), slurp(out), slurp(err));
}

// The whole grid (BC/DAgger x Concat/GA on easy) at a tiny size.
const nlohmann::json kTinyPreset = {{"name", "tiny"},          {"modes", {"easy"}}, {"rounds", 2},
                                    {"episodes_per_round", 6}, {"epochs", 1},       {"eval_episodes", 5},
                                    {"curve_eval_episodes", 3}, {"seed", 4},        {"batch", 8},
                                    {"actions", "greedy"},      {"env", {{"width", 64}, {"height", 48}}}};

// A fresh folder holding tiny.json.
fs::path tiny_folder(const std::string& name) {
  const fs::path dir = make_scratch_folder(name);
  std::ofstream(dir / "tiny.json") << kTinyPreset.dump();
  return dir;
}

std::string table_command(const fs::path& dir, const fs::path& out, const std::string& flags) {
  return std::string(RAYGATE_BINARY) + " table --config " + (dir / "tiny.json").string() + " --out " + out.string() +
         " " + flags;
}

// A printed table from its model rows to the wall-time line (the command above it differs).
std::string table_body(const std::string& s) {
  const size_t from = s.find("| model |");
  return from == std::string::npos ? std::string() : s.substr(from, s.find("Wall time") - from);
}

size_t count_of(const std::string& text, const std::string& part) {
  size_t n = 0;
  for (size_t p = 0; (p = text.find(part, p)) != std::string::npos; p += part.size()) ++n;
  return n;
}

// The full table's recorded cells (docs/tables/full, written before the records carried a
// schema) are found by the preset as it is now: nothing is trained or evaluated again.
TEST(TableRecordsTest, TheFullTablesRecordedCellsAreStillFound) {
  const fs::path dir = tiny_folder("recorded");
  const fs::path out = dir / "full";
  fs::copy(fs::path(RAYGATE_SOURCE_DIR) / "docs/tables/full", out, fs::copy_options::recursive);
  auto [code, table, err] = run_command(dir, "full",
                                        std::string(RAYGATE_BINARY) + " table --config " + RAYGATE_SOURCE_DIR +
                                            "/data/experiments/full.json --out " + out.string() + " --finished-only");
  ASSERT_EQ(code, 0) << err;
  EXPECT_EQ(count_of(err, kFinishedEarlier), 12u) << err;
  EXPECT_EQ(err.find(kLeftOut), std::string::npos) << err;
  EXPECT_EQ(count_of(err, "oracle ("), 3u) << err;
  EXPECT_EQ(table_body(slurp(out / "accuracy.md")),
            table_body(slurp(fs::path(RAYGATE_SOURCE_DIR) / "docs/tables/full/accuracy.md")))
      << "the same table from the same cells";
  for (const char* mode : {"easy", "medium", "hard"}) {
    const std::string file = std::string("oracle-") + mode + ".json";
    EXPECT_EQ(slurp(out / file), slurp(fs::path(RAYGATE_SOURCE_DIR) / "docs/tables/full" / file))
        << file << ": the oracle's row was found, not evaluated again";
  }
  fs::remove_all(dir);
}


// The whole grid at a tiny size through the command line: every file written, the table
// printed, and a rerun that recomputes nothing.
TEST(TableRunTest, RunsTheGridAndResumesWithoutRecomputing) {
  const fs::path dir = tiny_folder("table_run");
  const nlohmann::json& preset = kTinyPreset;
  const std::string cmd = table_command(dir, dir / "results", "--threads 2");
  // Runs `command` (the preset's table by default), its output kept under `tag`.
  auto run = [&](const std::string& tag, const std::string& command = "") {
    return run_command(dir, tag, command.empty() ? cmd : command);
  };
  auto [code, out, err] = run("first");
  ASSERT_EQ(code, 0) << err;
  for (const char* f : {"accuracy.md", "accuracy.csv", "accuracy.json", "learning_curve.png", "oracle-easy.json"})
    EXPECT_TRUE(fs::exists(dir / "results" / f)) << f;
  for (const char* cell : {"bc-concat-easy", "bc-ga-easy", "dagger-concat-easy", "dagger-ga-easy"}) {
    EXPECT_TRUE(fs::exists(dir / "results" / "cells" / cell / "result.json")) << cell;
    EXPECT_TRUE(fs::exists(dir / "results" / "cells" / cell / "final.h5")) << cell;
  }
  EXPECT_NE(out.find("| model | easy MT | easy ZSL | paper easy |"), std::string::npos) << out;
  EXPECT_NE(out.find("| DAgger GA | "), std::string::npos) << out;
  EXPECT_NE(out.find("| Oracle (direct, upper bound) | "), std::string::npos) << out;
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(dir / "results" / "accuracy.json"));
  ASSERT_EQ(j["cells"].size(), 4u);
  for (const auto& c : j["cells"]) {
    EXPECT_EQ(c["mt"]["episodes"].get<int>(), 5);
    EXPECT_EQ(c["zsl"]["episodes"].get<int>(), 5);
    EXPECT_EQ(c["curve"].size(), 2u);  // one MT point per round
    EXPECT_LE(c["mt"]["ci_low"].get<double>(), c["mt"]["accuracy"].get<double>());
    EXPECT_GE(c["mt"]["ci_high"].get<double>(), c["mt"]["accuracy"].get<double>());
    EXPECT_EQ(c["ran"]["gemm"], train::nn::gemm_backend_name(train::nn::gemm_backend()));
    EXPECT_EQ(c["ran"]["threads"], 2);
    EXPECT_TRUE(std::regex_match(c["ran"]["finished"].get<std::string>(),
                                 std::regex("20[0-9]{2}-[01][0-9]-[0-3][0-9]T[0-2][0-9]:[0-5][0-9]Z")))
        << c["ran"];
  }
  EXPECT_NE(out.find(std::string("Trained with GEMM kernel ") +
                     train::nn::gemm_backend_name(train::nn::gemm_backend()) + " at 2 threads (4 cells)."),
            std::string::npos)
      << out;
  // Each DAgger cell takes round 1 (beta 1) from the BC cell of its model.
  EXPECT_EQ(count_of(err, "the same as BC's round 1, copied from"), 2u) << err;
  const auto mtime = fs::last_write_time(dir / "results" / "cells" / "dagger-ga-easy" / "final.h5");

  auto [code2, out2, err2] = run("second");
  ASSERT_EQ(code2, 0) << err2;
  EXPECT_EQ(count_of(err2, "finished earlier"), 4u) << err2;
  EXPECT_EQ(err2.find("generating"), std::string::npos) << err2;
  EXPECT_EQ(fs::last_write_time(dir / "results" / "cells" / "dagger-ga-easy" / "final.h5"), mtime);
  // The same table, but for the wall-time line.
  EXPECT_EQ(out2.substr(0, out2.find("Wall time")), out.substr(0, out.find("Wall time")));

  // The cells' and the oracle's result files alone (no checkpoints, no data: what a table
  // kept in a repository holds) give the same table without training.
  const fs::path kept = dir / "kept";
  for (const char* cell : {"bc-concat-easy", "bc-ga-easy", "dagger-concat-easy", "dagger-ga-easy"}) {
    fs::create_directories(kept / "cells" / cell);
    fs::copy_file(dir / "results" / "cells" / cell / "result.json", kept / "cells" / cell / "result.json");
  }
  fs::copy_file(dir / "results" / "oracle-easy.json", kept / "oracle-easy.json");
  const std::string kept_cmd = table_command(dir, kept, "--threads 1");
  auto [kept_code, kept_out, kept_err] = run("kept", kept_cmd);
  ASSERT_EQ(kept_code, 0) << kept_err;
  EXPECT_FALSE(table_body(out).empty()) << out;
  EXPECT_EQ(table_body(kept_out), table_body(out));
  EXPECT_FALSE(fs::exists(kept / "cells" / "dagger-ga-easy" / "final.h5")) << "nothing was trained";

  // With a cell still to run, --finished-only writes the table of the others and trains nothing.
  fs::remove(kept / "cells" / "bc-ga-easy" / "result.json");
  auto [partial_code, partial, partial_err] = run("partial", kept_cmd + " --finished-only");
  ASSERT_EQ(partial_code, 0) << partial_err;
  EXPECT_EQ(partial.find("| BC GA |"), std::string::npos) << "a row only for cells that finished\n" << partial;
  EXPECT_NE(partial.find("| BC Concat | 0."), std::string::npos) << partial;
  EXPECT_NE(partial.find("| DAgger GA | 0."), std::string::npos) << partial;
  EXPECT_NE(partial_err.find("BC GA easy: not finished, left out"), std::string::npos) << partial_err;
  EXPECT_EQ(partial_err.find("generating"), std::string::npos) << partial_err;
  EXPECT_FALSE(fs::exists(kept / "cells" / "bc-ga-easy" / "result.json"));
  EXPECT_TRUE(fs::is_empty(kept / "cells" / "bc-ga-easy")) << "nothing written for the missing cell";

  // Sampled actions change only the evaluation: every cell is scored again without
  // training, and its greedy scores are the first run's (same networks, same maps).
  nlohmann::json sampled = preset;
  sampled["actions"] = "sample";
  std::ofstream(dir / "tiny.json") << sampled.dump();
  auto [code3, out3, err3] = run("third");
  ASSERT_EQ(code3, 0) << err3;
  EXPECT_EQ(err3.find("generating"), std::string::npos) << err3;
  EXPECT_EQ(err3.find("finished earlier"), std::string::npos) << err3;
  EXPECT_EQ(fs::last_write_time(dir / "results" / "cells" / "dagger-ga-easy" / "final.h5"), mtime);
  EXPECT_NE(out3.find("| DAgger GA (greedy) | "), std::string::npos) << out3;
  const nlohmann::json j3 = nlohmann::json::parse(std::ifstream(dir / "results" / "accuracy.json"));
  EXPECT_EQ(j3["actions"], "sample");
  ASSERT_EQ(j3["cells"].size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(j3["cells"][i]["greedy_mt"], j["cells"][i]["mt"]) << i;
    EXPECT_EQ(j3["cells"][i]["greedy_zsl"], j["cells"][i]["zsl"]) << i;
    EXPECT_EQ(j3["cells"][i]["mt"]["episodes"].get<int>(), 5);
    EXPECT_EQ(j3["cells"][i]["curve"], j["cells"][i]["curve"]) << i;  // the curve stays greedy
  }
  fs::remove_all(dir);
}

// --jobs 2 trains the cells two at a time, each in its own process: the same networks as one
// after the other at the same thread count, so the same table; a rerun trains nothing.
TEST(TableRunTest, JobsTrainTheSameCellsSideBySide) {
  const fs::path dir = tiny_folder("table_jobs");
  auto [serial_code, serial, serial_err] = run_command(dir, "serial", table_command(dir, dir / "serial", "--threads 1"));
  ASSERT_EQ(serial_code, 0) << serial_err;
  const std::string jobs_cmd = table_command(dir, dir / "jobs", "--threads 1 --jobs 2");
  auto [code, out, err] = run_command(dir, "jobs", jobs_cmd);
  ASSERT_EQ(code, 0) << err;
  EXPECT_FALSE(table_body(serial).empty()) << serial;
  EXPECT_EQ(table_body(out), table_body(serial));
  EXPECT_EQ(table_body(slurp(dir / "jobs" / "accuracy.md")), table_body(slurp(dir / "serial" / "accuracy.md")));
  EXPECT_NE(slurp(dir / "jobs" / "accuracy.md").find("--threads 1 --jobs 2"), std::string::npos) << "its command";
  EXPECT_NE(err.find("0 cells finished earlier, 4 to run, 2 at a time at 1 thread each"), std::string::npos) << err;
  EXPECT_EQ(count_of(err, ": started (process "), 4u) << err;
  EXPECT_EQ(count_of(err, "dagger: round 2/2 (dagger ga easy"), count_of(serial_err, "dagger: round 2/2 (dagger ga easy"))
      << "the cells' round lines are shown here\n" << err;
  EXPECT_EQ(err.find("epoch 1/1"), std::string::npos) << "the per-epoch lines stay in the logs\n" << err;
  EXPECT_EQ(err.find("left out"), std::string::npos) << "nor what a cell's process says of the others\n" << err;
  EXPECT_EQ(count_of(err, "table: cell 4/4 DAgger GA easy: MT "), 1u) << err;
  for (const char* cell : {"bc-concat-easy", "bc-ga-easy", "dagger-concat-easy", "dagger-ga-easy"}) {
    const std::string log = slurp(dir / "jobs" / "cells" / cell / "log.txt");
    EXPECT_NE(log.find("epoch 1/1"), std::string::npos) << cell << "\n" << log;
    EXPECT_TRUE(fs::exists(dir / "jobs" / "cells" / cell / "result.json")) << cell;
  }
  auto [again_code, again, again_err] = run_command(dir, "again", jobs_cmd);
  ASSERT_EQ(again_code, 0) << again_err;
  EXPECT_NE(again_err.find("4 cells finished earlier, 0 to run"), std::string::npos) << again_err;
  EXPECT_EQ(again_err.find("started"), std::string::npos) << again_err;
  EXPECT_EQ(table_body(again), table_body(serial));
  fs::remove_all(dir);
}

// A cell that fails stops new cells from starting, the running ones finish, the table of the
// finished ones is written, and the error names the cell and its log.
TEST(TableRunTest, JobsStopStartingCellsAfterOneFails) {
  const fs::path dir = tiny_folder("table_jobs_fail");
  const fs::path out = dir / "results";
  // A file where BC GA's shards go: its run cannot make its data folder.
  fs::create_directories(out / "cells" / "bc-ga-easy");
  std::ofstream(out / "cells" / "bc-ga-easy" / "data") << "not a folder";
  auto [code, printed, err] = run_command(dir, "fail", table_command(dir, out, "--threads 1 --jobs 2"));
  EXPECT_NE(code, 0);
  const std::string log = (out / "cells" / "bc-ga-easy" / "log.txt").string();
  EXPECT_NE(err.find("raygate: error: cell bc-ga-easy failed (exit status 1; its log: " + log + ")"), std::string::npos)
      << err;
  EXPECT_NE(slurp(log).find("raygate: error: "), std::string::npos) << slurp(log);
  EXPECT_TRUE(fs::exists(out / "cells" / "bc-concat-easy" / "result.json")) << "the running cell finished";
  EXPECT_FALSE(fs::exists(out / "cells" / "dagger-concat-easy")) << "no cell started after the failure";
  EXPECT_FALSE(fs::exists(out / "cells" / "dagger-ga-easy"));
  const std::string md = slurp(out / "accuracy.md");
  EXPECT_NE(md.find("| BC Concat | 0."), std::string::npos) << md;
  EXPECT_EQ(md.find("| BC GA |"), std::string::npos) << md;

  // A cell the preset does not have, and flags that contradict each other, fail at once.
  auto [bad_code, bad_out, bad_err] = run_command(dir, "bad", table_command(dir, out, "--cell dagger-ga-medium"));
  EXPECT_NE(bad_code, 0);
  EXPECT_NE(bad_err.find("raygate: error: no cell dagger-ga-medium in preset 'tiny'"), std::string::npos) << bad_err;
  auto [both_code, both_out, both_err] = run_command(dir, "both", table_command(dir, out, "--jobs 2 --finished-only"));
  EXPECT_NE(both_code, 0);
  EXPECT_NE(both_err.find("raygate: error: --jobs excludes --finished-only"), std::string::npos) << both_err;
  fs::remove_all(dir);
}

// Every process whose command line mentions `part`.
std::vector<int> processes_mentioning(const std::string& part) {
  std::vector<int> found;
  for (const auto& entry : fs::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmdline = slurp(entry.path() / "cmdline");
    if (cmdline.find(part) != std::string::npos && std::stoi(name) != getpid()) found.push_back(std::stoi(name));
  }
  return found;
}

// Killing `table --jobs` with SIGKILL takes its cells' processes with it, and a rerun
// finishes the table.
TEST(TableRunTest, KillingJobsStopsItsCellsAndARerunFinishes) {
  const fs::path dir = tiny_folder("table_jobs_kill");
  const fs::path out = dir / "results";
  reliability::Child table({"table", "--config", (dir / "tiny.json").string(), "--out", out.string(), "--threads", "1",
                            "--jobs", "2"},
                           (dir / "killed").string());
  const fs::path first_log = out / "cells" / "bc-concat-easy" / "log.txt";
  for (int i = 0; i < 6000 && !(fs::exists(first_log) && fs::file_size(first_log) > 0); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_TRUE(fs::exists(first_log)) << "no cell started";
  table.kill9();
  EXPECT_EQ(table.wait().signal, SIGKILL);
  const std::string cmd = table_command(dir, out, "--threads 1 --jobs 2");
  std::vector<int> left = processes_mentioning(out.string());
  for (int i = 0; i < 25 && !left.empty(); ++i) {  // half a second: an orphaned cell would train on for longer
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    left = processes_mentioning(out.string());
  }
  EXPECT_TRUE(left.empty()) << left.size() << " cell processes outlived the table, e.g. pid " << left[0];
  auto [code, printed, err] = run_command(dir, "rerun", cmd);
  ASSERT_EQ(code, 0) << err;
  for (const char* cell : {"bc-concat-easy", "bc-ga-easy", "dagger-concat-easy", "dagger-ga-easy"})
    EXPECT_TRUE(fs::exists(out / "cells" / cell / "result.json")) << cell;
  EXPECT_NE(printed.find("| DAgger GA | 0."), std::string::npos) << printed;
  fs::remove_all(dir);
}

// --cell trains only the named cells; the others are left out of the table unless finished.
TEST(TableRunTest, CellTrainsOnlyTheNamedCell) {
  const fs::path dir = tiny_folder("table_cell");
  const fs::path out = dir / "results";
  auto [code, printed, err] = run_command(dir, "cell", table_command(dir, out, "--threads 1 --cell bc-ga-easy"));
  ASSERT_EQ(code, 0) << err;
  EXPECT_TRUE(fs::exists(out / "cells" / "bc-ga-easy" / "result.json"));
  EXPECT_FALSE(fs::exists(out / "cells" / "bc-concat-easy"));
  EXPECT_NE(err.find("BC Concat easy: not finished, left out (not a --cell)"), std::string::npos) << err;
  EXPECT_NE(printed.find("| BC GA | 0."), std::string::npos) << printed;
  EXPECT_EQ(printed.find("| BC Concat |"), std::string::npos) << printed;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace raygate::eval
