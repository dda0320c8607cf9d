// Running the table: the grid through the command line, resumed, side by side (--jobs), one
// cell (--cell), the finished cells only, and the recorded full table's cells.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <thread>
#include <tuple>

#include "eval/table.hpp"
#include "train/checkpoint.hpp"
#include "tests/reliability_process.hpp"
#include "tests/table_output.hpp"
#include "train/nn/gemm.hpp"

namespace raygate::eval {
namespace {

namespace fs = std::filesystem;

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


// With "seeds" added, the full preset still finds its recorded cells (seed 1, its "seed") as
// they are, and leaves the other seed's cells out: their folders and keys are others.
TEST(TableRecordsTest, TheFullTablesRecordedCellsAreFoundWithMoreSeeds) {
  const fs::path dir = tiny_folder("recorded_seeds");
  const fs::path out = dir / "full";
  fs::copy(fs::path(RAYGATE_SOURCE_DIR) / "docs/tables/full", out, fs::copy_options::recursive);
  nlohmann::json preset = nlohmann::json::parse(std::ifstream(fs::path(RAYGATE_SOURCE_DIR) / "data/experiments/full.json"));
  preset["seeds"] = {1, 2};
  std::ofstream(dir / "full.json") << preset.dump();
  auto [code, table, err] = run_command(dir, "full",
                                        std::string(RAYGATE_BINARY) + " table --config " + (dir / "full.json").string() +
                                            " --out " + out.string() + " --finished-only");
  ASSERT_EQ(code, 0) << err;
  EXPECT_EQ(count_of(err, kFinishedEarlier), 12u) << err;
  EXPECT_EQ(count_of(err, kLeftOut), 12u) << err;
  EXPECT_NE(err.find("DAgger GA hard seed 2: not finished, left out (--finished-only)"), std::string::npos) << err;
  EXPECT_EQ(count_of(err, "seed 1" + std::string(kFinishedEarlier)), 12u) << err;
  EXPECT_NE(table.find("| DAgger GA | 0.976 (1 of 2 seeds) |"), std::string::npos) << table;
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(out / "accuracy.json"));
  ASSERT_EQ(j["cells"].size(), 12u);
  for (const auto& c : j["cells"]) EXPECT_EQ(c["seed"], 1) << c;
  EXPECT_FALSE(fs::exists(out / "cells" / "dagger-ga-hard-s2" / "result.json"));
  fs::remove_all(dir);
}

// A preset of two seeds runs each cell twice, at each seed (its run's and its evaluation's),
// the second seed's in folders of their own, side by side with --jobs; --cell NAME-sSEED
// trains that one only.
TEST(TableRunTest, EachCellRunsOncePerSeed) {
  const fs::path dir = make_scratch_folder("table_seeds");
  nlohmann::json preset = kTinyPreset;
  preset["models"] = {"ga"};
  preset["rounds"] = 1;  // DAgger's one round is BC's: copied when BC's cell has finished
  preset["seeds"] = {4, 9};
  std::ofstream(dir / "tiny.json") << preset.dump();
  const fs::path out = dir / "results";
  const std::string jobs_cmd = table_command(dir, out, "--threads 1 --jobs 2");
  auto [code, printed, err] = run_command(dir, "seeds", jobs_cmd);
  ASSERT_EQ(code, 0) << err;
  EXPECT_NE(err.find("0 cells finished earlier, 4 to run"), std::string::npos) << err;
  EXPECT_NE(err.find("bc-ga-easy-s9: started (process "), std::string::npos) << err;
  EXPECT_NE(err.find("cell 1/4 BC GA easy seed 4: "), std::string::npos) << err;
  EXPECT_NE(err.find("cell 3/4 BC GA easy seed 9: "), std::string::npos) << err;
  std::map<uint64_t, nlohmann::json> by_seed;
  for (const char* cell : {"bc-ga-easy", "bc-ga-easy-s9"}) {
    const nlohmann::json record = nlohmann::json::parse(std::ifstream(out / "cells" / cell / "result.json"));
    const uint64_t seed = record["options"]["seed"].get<uint64_t>();
    EXPECT_EQ(record["key"]["seed"], seed) << cell << ": evaluated at its own seed";
    EXPECT_EQ(record["cell"]["seed"], seed) << cell;
    by_seed[seed] = record;
  }
  ASSERT_EQ(by_seed.size(), 2u) << "two seeds";
  EXPECT_TRUE(by_seed.count(4) && by_seed.count(9));
  // The seed-4 cell is the one a single-seed preset at seed 4 records: the same key and options.
  const ExperimentConfig one = ExperimentConfig::from_json([&] {
    nlohmann::json p = preset;
    p.erase("seeds");
    return p;
  }());
  EXPECT_EQ(by_seed[4]["options"], cell_options(one, "bc", "ga", "easy", (out / "cells" / "bc-ga-easy").string(), 1,
                                                true).to_json());
  // Each seed's maps: its shard is named by its own run seed.
  auto shard_names = [&](const char* cell) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(out / "cells" / cell / "data")) names.push_back(e.path().filename());
    return names;
  };
  EXPECT_NE(shard_names("bc-ga-easy"), shard_names("bc-ga-easy-s9"));
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(out / "accuracy.json"));
  EXPECT_EQ(j["seeds"], nlohmann::json({4, 9}));
  ASSERT_EQ(j["cells"].size(), 4u);
  ASSERT_EQ(j["aggregate"].size(), 2u);
  EXPECT_EQ(j["aggregate"][0]["algo"], "bc");
  EXPECT_EQ(j["aggregate"][0]["mt"]["seeds"], 2);
  EXPECT_NEAR(j["aggregate"][0]["mt"]["mean"].get<double>(),
              (j["cells"][0]["mt"]["accuracy"].get<double>() + j["cells"][2]["mt"]["accuracy"].get<double>()) / 2,
              1e-12);
  EXPECT_NE(printed.find("Each cell ran once per seed (4, 9)"), std::string::npos) << printed;
  auto [again_code, again, again_err] = run_command(dir, "again", jobs_cmd);
  ASSERT_EQ(again_code, 0) << again_err;
  EXPECT_NE(again_err.find("4 cells finished earlier, 0 to run"), std::string::npos) << again_err;

  // --cell with a seed: only that seed's cells train, in a fresh folder, the DAgger cell taking
  // its round 1 from the BC cell of its own seed.
  const fs::path only = dir / "only";
  auto [only_code, only_printed, only_err] =
      run_command(dir, "only", table_command(dir, only, "--threads 1 --cell bc-ga-easy-s9 --cell dagger-ga-easy-s9"));
  ASSERT_EQ(only_code, 0) << only_err;
  EXPECT_TRUE(fs::exists(only / "cells" / "bc-ga-easy-s9" / "result.json"));
  EXPECT_TRUE(fs::exists(only / "cells" / "dagger-ga-easy-s9" / "result.json"));
  EXPECT_FALSE(fs::exists(only / "cells" / "bc-ga-easy")) << "the other seed's cell did not run";
  EXPECT_FALSE(fs::exists(only / "cells" / "dagger-ga-easy"));
  EXPECT_NE(only_err.find("BC GA easy seed 4: not finished, left out (not a --cell)"), std::string::npos) << only_err;
  EXPECT_NE(only_err.find("the same as BC's round 1, copied from " + (only / "cells" / "bc-ga-easy-s9").string()),
            std::string::npos)
      << only_err;
  EXPECT_EQ(nlohmann::json::parse(std::ifstream(only / "cells" / "bc-ga-easy-s9" / "result.json"))["cell"]["mt"],
            by_seed[9]["cell"]["mt"])
      << "the same cell as in the run of both seeds";
  auto [bad_code, bad_out, bad_err] = run_command(dir, "bad", table_command(dir, only, "--cell bc-ga-easy-s5"));
  EXPECT_NE(bad_code, 0);
  EXPECT_NE(bad_err.find("raygate: error: no cell bc-ga-easy-s5 in preset 'tiny' (its cells: bc-ga-easy, dagger-ga-easy, bc-ga-easy-s9, "
                           "dagger-ga-easy-s9)"),
            std::string::npos)
      << bad_err;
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

// A preset's ga-lstm cell: trained on whole episodes (the per-state settings off), its
// DAgger rounds and evaluation acting with the network's memory, and compared with the
// paper's A3C GA agent.
TEST(TableRunTest, ARecurrentCellRunsWithItsMemoryBesideThePapersA3C) {
  const fs::path dir = make_scratch_folder("table_recurrent");
  nlohmann::json preset = kTinyPreset;
  preset["models"] = {"ga-lstm"};
  preset["algos"] = {"dagger"};
  preset["actions"] = "sample";
  std::ofstream(dir / "tiny.json") << preset.dump();
  const fs::path out = dir / "results";
  auto [code, printed, err] = run_command(dir, "recurrent", table_command(dir, out, "--threads 1"));
  ASSERT_EQ(code, 0) << err;
  const nlohmann::json record =
      nlohmann::json::parse(std::ifstream(out / "cells" / "dagger-ga-lstm-easy" / "result.json"));
  const nlohmann::json& settings = record["options"]["settings"];
  EXPECT_EQ(settings["relabel"], 0) << settings;
  EXPECT_EQ(settings["frame_instructions"], 1) << settings;
  EXPECT_EQ(settings["drop_repeats"], false) << settings;
  EXPECT_EQ(train::load_checkpoint_header((out / "cells" / "dagger-ga-lstm-easy" / "round-2.h5").string()).model_kind,
            "ga-lstm");
  EXPECT_NE(printed.find("| DAgger GA-LSTM | 0."), std::string::npos) << printed;
  EXPECT_NE(printed.find("1.00 / 0.81"), std::string::npos) << printed;  // the paper's A3C GA, easy
  fs::remove_all(dir);
}

// --cell-index K (a Slurm array task's index) trains the preset's K-th cell alone.
TEST(TableRunTest, CellIndexTrainsThePresetsKthCell) {
  const fs::path dir = tiny_folder("table_cell_index");
  const fs::path out = dir / "results";
  const std::vector<std::string> names = cell_names(ExperimentConfig::load((dir / "tiny.json").string()));
  ASSERT_GE(names.size(), 2u);
  auto [code, printed, err] = run_command(dir, "index", table_command(dir, out, "--threads 1 --cell-index 1"));
  ASSERT_EQ(code, 0) << err;
  EXPECT_TRUE(fs::exists(out / "cells" / names[1] / "result.json")) << names[1];
  EXPECT_FALSE(fs::exists(out / "cells" / names[0])) << names[0];
  const std::string past = std::to_string(names.size());
  auto [bad_code, bad_printed, bad_err] = run_command(dir, "bad", table_command(dir, out, "--cell-index " + past));
  EXPECT_NE(bad_code, 0);
  EXPECT_NE(bad_err.find("--cell-index " + past + " is past the preset's " + past + " cells"), std::string::npos)
      << bad_err;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace raygate::eval
