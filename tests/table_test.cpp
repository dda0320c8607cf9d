// The accuracy table's writers: Markdown in the paper's layout with intervals and the
// paper's numbers, CSV, JSON, the learning-curve PNG.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "eval/plot.hpp"
#include "eval/table.hpp"
#include "tests/scratch_test.hpp"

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
                     {0.5, 0.8, 0.9, 0.96}, 120, "cells/dagger-ga-easy", {}, {}, "", 0, "", 1});
  t.cells.push_back({"bc", "concat", "easy", score(80, 100, 0.7112, 0.8666), score(60, 100, 0.5020, 0.6906),
                     {0.4, 0.6, 0.7, 0.8}, 100, "cells/bc-concat-easy", {}, {}, "", 0, "", 1});
  t.oracle.push_back({"easy", "direct", score(100, 100, 0.9630, 1.0), score(100, 100, 0.9630, 1.0), 1});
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
  // The recurrent network's cells beside the paper's A3C GA agent (its footnote to Table 1).
  EXPECT_DOUBLE_EQ(paper_number("dagger", "ga-lstm", "medium")->mt, 0.89);
  EXPECT_DOUBLE_EQ(paper_number("bc", "ga-lstm", "hard")->zsl, 0.73);
  EXPECT_EQ(row_name("dagger", "ga-lstm"), "DAgger GA-LSTM");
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
  // One seed: no aggregate rows (each cell's row is its only seed's).
  EXPECT_EQ(lines[0], "algo,model,mode,split,episodes,successes,accuracy,ci_low,ci_high,paper,actions,seed,seeds,sd,min,max");
  EXPECT_EQ(lines[1], "bc,concat,easy,mt,100,80,0.8000,0.7112,0.8666,0.86,greedy,1,1,,,");
  EXPECT_EQ(lines[2], "bc,concat,easy,zsl,100,60,0.6000,0.5020,0.6906,0.71,greedy,1,1,,,");
  EXPECT_EQ(lines[3], "dagger,ga,easy,mt,100,96,0.9600,0.9016,0.9843,0.94,greedy,1,1,,,");
  EXPECT_EQ(lines[5], "oracle,direct,easy,mt,100,100,1.0000,0.9630,1.0000,,,1,1,,,");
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
  EXPECT_EQ(lines[1], "bc,concat,easy,mt,100,80,0.8000,0.7112,0.8666,0.86,sample,1,1,,,");
  EXPECT_EQ(lines[3], "bc,concat,easy,mt,100,75,0.7500,0.6557,0.8242,0.86,greedy,1,1,,,");
  EXPECT_EQ(lines[8], "dagger,ga,easy,zsl,100,70,0.7000,0.6042,0.7810,0.85,greedy,1,1,,,");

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

}  // namespace
}  // namespace raygate::eval
