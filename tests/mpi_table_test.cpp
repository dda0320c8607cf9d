// `mpirun -np N raygate table`: the cells left spread over groups of ranks, rank 0 writes the
// table. A cell trained by one rank is the one-process cell bit for bit (same thread count);
// a cell trained by a group of two matches it within float rounding; a rank killed mid-run
// stops the job within seconds and a rerun ends with the uninterrupted run's table.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "train/checkpoint.hpp"
#include "tests/mpi_job_run.hpp"
#include "tests/weights_difference.hpp"
#include "tests/scratch_test.hpp"
#include "tests/table_output.hpp"

namespace raygate {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The table tests' tiny grid (tests/table_run_test.cpp): BC/DAgger x Concat/GA on easy.
const json kTinyPreset = {{"name", "tiny"},          {"modes", {"easy"}}, {"rounds", 2},
                          {"episodes_per_round", 6}, {"epochs", 1},       {"eval_episodes", 5},
                          {"curve_eval_episodes", 3}, {"seed", 4},        {"batch", 8},
                          {"actions", "greedy"},      {"env", {{"width", 64}, {"height", 48}}}};
const std::vector<std::string> kCells = {"bc-concat-easy", "bc-ga-easy", "dagger-concat-easy", "dagger-ga-easy"};

class MpiTable : public ScratchTest {
 protected:
  MpiTable() : ScratchTest("mpi-table") {}
  void write_preset(const json& preset) { std::ofstream(path("tiny.json")) << preset.dump(); }
  // The table command, its printed table kept in OUT.printed (exec: each rank is a raygate process).
  std::string table(const std::string& out, const std::string& flags = "--threads 1") {
    return "sh -c 'exec " + std::string(RAYGATE_BINARY) + " table --config " + path("tiny.json") + " --out " + out + " " +
           flags + " > " + out + ".printed'";
  }
};

json record(const std::string& out, const std::string& cell) {
  std::ifstream in(out + "/cells/" + cell + "/result.json");
  return json::parse(in);
}

// A cell's record without what differs between any two runs: when it finished and its wall time.
json without_times(json r) {
  r["cell"].erase("wall_seconds");
  r["cell"]["ran"].erase("finished");
  return r;
}

// 2 ranks: two groups of one rank, each DAgger cell copying round 1 from the BC cell its
// group trained before it. 3 ranks: three groups, and both DAgger cells train their own round
// 1 (their BC cells are another group's). Either way every cell is the one-process cell.
TEST_F(MpiTable, RanksTrainTheCellsOfOneProcessBitForBit) {
  write_preset(kTinyPreset);
  const std::string one = path("one");
  const Finished a = run(table(one), path("one.err"));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const std::map<int, std::vector<std::string>> groups = {
      {2, {"group 0 (rank 0): bc-concat-easy, dagger-concat-easy", "group 1 (rank 1): bc-ga-easy, dagger-ga-easy"}},
      {3, {"group 0 (rank 0): bc-concat-easy, dagger-ga-easy", "group 1 (rank 1): bc-ga-easy",
           "group 2 (rank 2): dagger-concat-easy"}}};
  for (const auto& [n, lines] : groups) {
    const std::string out = path("np" + std::to_string(n));
    const Finished b = run(mpirun(n) + table(out), out + ".err");
    ASSERT_EQ(b.exit_code, 0) << b.err;
    EXPECT_NE(b.err.find("0 cells finished earlier, 4 to train on " + std::to_string(n) + " ranks in " +
                         std::to_string(n) + " groups at 1 thread per rank"),
              std::string::npos) << b.err;
    for (const std::string& line : lines) EXPECT_NE(b.err.find("table: " + line + "\n"), std::string::npos) << line << "\n" << b.err;
    EXPECT_NE(b.err.find("cell 2/4 BC GA easy: 2 rounds of 6 episodes, 1 epochs each, group 1 (rank 1)"),
              std::string::npos) << b.err;
    EXPECT_EQ(count_of(b.err, "the same as BC's round 1, copied from"), n == 2 ? 2u : 0u) << b.err;
    auto mtime = [](const std::string& p) { return fs::last_write_time(p); };
    for (const std::string& cell : kCells) {
      EXPECT_EQ(without_times(record(out, cell)), without_times(record(one, cell))) << n << " ranks, " << cell;
      EXPECT_EQ(max_difference(one + "/cells/" + cell + "/final.h5", out + "/cells/" + cell + "/final.h5"), 0.0)
          << n << " ranks, " << cell;
      EXPECT_GE(mtime(out + "/accuracy.md"), mtime(out + "/cells/" + cell + "/result.json"))
          << "the table is written after every cell";
    }
    const std::string printed = read_text(out + ".printed");
    EXPECT_EQ(count_of(printed, "| model |"), 1u) << "rank 0 alone prints the table\n" << printed;
    EXPECT_FALSE(table_body(printed).empty()) << printed;
    EXPECT_EQ(table_body(printed), table_body(read_text(one + ".printed")));
    EXPECT_EQ(table_body(read_text(out + "/accuracy.md")), table_body(read_text(one + "/accuracy.md")));
    EXPECT_NE(read_text(out + "/accuracy.md").find("mpirun -np " + std::to_string(n) + " raygate table"),
              std::string::npos) << "its command";
    for (const char* f : {"accuracy.csv", "accuracy.json", "learning_curve.png"})
      EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
    for (const auto& e : fs::recursive_directory_iterator(out))
      EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
  }
}

TEST_F(MpiTable, RanksBeyondTheCellsLeftTrainOneCellDataParallel) {
  json preset = kTinyPreset;
  preset["models"] = {"ga"};  // two cells: bc-ga-easy, dagger-ga-easy
  write_preset(preset);
  const std::string one = path("one"), two = path("two");
  const Finished a = run(table(one), path("one.err"));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  // BC finished earlier: one cell left for two ranks.
  fs::create_directories(two + "/cells");
  fs::copy(one + "/cells/bc-ga-easy", two + "/cells/bc-ga-easy", fs::copy_options::recursive);
  const Finished b = run(mpirun(2) + table(two), path("two.err"));
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_NE(b.err.find("1 cells finished earlier, 1 to train on 2 ranks in 1 group"), std::string::npos) << b.err;
  EXPECT_NE(b.err.find("group 0 (ranks 0-1): dagger-ga-easy"), std::string::npos) << b.err;
  EXPECT_NE(b.err.find("on each of 2 ranks"), std::string::npos) << "trained data-parallel\n" << b.err;
  const json r1 = record(one, "dagger-ga-easy"), r2 = record(two, "dagger-ga-easy");
  EXPECT_EQ(r2["cell"]["ran"]["ranks"], 2);
  EXPECT_EQ(r2["options"], r1["options"]);
  // Data-parallel sums round differently: the weights agree within float rounding, the scores exactly.
  const double d = max_difference(one + "/cells/dagger-ga-easy/final.h5", two + "/cells/dagger-ga-easy/final.h5");
  EXPECT_LT(d, 1e-4);
  std::printf("dagger-ga-easy on 2 ranks vs 1 process: largest weight difference %.3g\n", d);
  for (const char* score : {"mt", "zsl"}) EXPECT_EQ(r2["cell"][score], r1["cell"][score]) << score;
  EXPECT_EQ(r2["cell"]["curve"], r1["cell"]["curve"]);
  // --finished-only, in one process, assembles the table rank 0 wrote.
  const Finished c = run(table(two, "--finished-only"), path("finished.err"));
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_FALSE(table_body(read_text(two + ".printed")).empty());
  EXPECT_EQ(table_body(read_text(two + ".printed")), table_body(read_text(two + "/accuracy.md")));
  EXPECT_NE(read_text(two + ".printed").find("at 1 thread on each of 2 ranks (1 cell)"), std::string::npos)
      << read_text(two + ".printed");
}

TEST_F(MpiTable, AKilledRankStopsTheJobAndARerunGivesTheUninterruptedTable) {
  write_preset(kTinyPreset);
  const std::string straight = path("straight"), out = path("killed");
  const Finished s = run(mpirun(2) + table(straight), path("straight.err"));
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const int mpirun_pid = start_in_background(mpirun(2) + table(out), path("killed.err"));
  ASSERT_GT(mpirun_pid, 0);
  // Killed once a cell has recorded its round 1, before any cell has finished.
  auto any_round_recorded = [&] {
    for (const std::string& cell : kCells)
      if (fs::exists(out + "/cells/" + cell + "/state.json")) return true;
    return false;
  };
  const auto started = std::chrono::steady_clock::now();
  while (!any_round_recorded() && std::chrono::steady_clock::now() - started < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(any_round_recorded()) << "no round recorded within 120 s";
  const int rank_pid = newest_rank(mpirun_pid, "raygate");
  ASSERT_GT(rank_pid, 0);
  ASSERT_EQ(::kill(rank_pid, SIGKILL), 0);
  std::vector<std::string> recorded;  // what was written before the kill must still be there
  for (const std::string& cell : kCells)
    for (const char* f : {"state.json", "result.json"})
      if (fs::exists(out + "/cells/" + cell + "/" + f)) recorded.push_back(out + "/cells/" + cell + "/" + f);
  const double seconds = seconds_until_gone(mpirun_pid, 30);
  ASSERT_GE(seconds, 0) << "mpirun still running 30 s after a rank was killed";
  EXPECT_LT(seconds, 10);
  std::printf("mpirun stopped %.1f s after the kill\n", seconds);
  const std::string err = read_text(path("killed.err"));
  EXPECT_EQ(count_of(err, "exited on signal 9"), 1u) << err;
  EXPECT_NE(err.find("process rank "), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out + "/accuracy.md")) << "the job finished before the kill: nothing was tested";
  for (const std::string& f : recorded) EXPECT_TRUE(fs::exists(f)) << f << " was lost";
  const Finished r = run(mpirun(2) + table(out), path("rerun.err"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The killed cells go on from what they recorded (rank 0 may finish a round before mpirun stops it).
  EXPECT_TRUE(r.err.find("resuming ") != std::string::npos || r.err.find(": reusing ") != std::string::npos ||
              r.err.find("rounds already finished") != std::string::npos)
      << "nothing of the killed run was reused\n" << r.err;
  EXPECT_FALSE(table_body(read_text(out + "/accuracy.md")).empty());
  EXPECT_EQ(table_body(read_text(out + "/accuracy.md")), table_body(read_text(straight + "/accuracy.md")));
  for (const std::string& cell : kCells) {
    EXPECT_EQ(without_times(record(out, cell)), without_times(record(straight, cell))) << cell;
    EXPECT_EQ(max_difference(straight + "/cells/" + cell + "/final.h5", out + "/cells/" + cell + "/final.h5"), 0.0)
        << cell;
  }
}

}  // namespace
}  // namespace raygate
