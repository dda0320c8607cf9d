// The table's and DAgger's records go through the one atomic replace: after a tiny table
// cell through the command line, no temporary is left and every JSON record parses; a rerun
// replaces result.json and the table files by rename (a hard link to the old file keeps the
// old bytes), never by writing into the old file.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/reliability_process.hpp"
#include "tests/scratch_test.hpp"

namespace raygate {
namespace {

namespace fs = std::filesystem;
using reliability::read_text;
using reliability::write_text;

class AtomicWritersTest : public ScratchTest {
 protected:
  AtomicWritersTest() : ScratchTest("atomic_writers") {}

  // One BC GA cell on easy at a tiny size.
  reliability::Outcome run_cell(const std::string& tag) {
    return reliability::run({"table", "--config", path("tiny.json"), "--out", path("table"), "--cell", "bc-ga-easy",
                             "--threads", "1"},
                            path(tag));
  }
};

TEST_F(AtomicWritersTest, TableCellRecordsAreWholeAndReplacedByRename) {
  const nlohmann::json tiny = {{"name", "tiny"},          {"modes", {"easy"}}, {"rounds", 2},
                               {"episodes_per_round", 6}, {"epochs", 1},       {"eval_episodes", 5},
                               {"curve_eval_episodes", 3}, {"seed", 4},        {"batch", 8},
                               {"env", {{"width", 64}, {"height", 48}}}};
  write_text(path("tiny.json"), tiny.dump());
  const reliability::Outcome first = run_cell("first");
  ASSERT_TRUE(first.exited(0)) << first.describe();

  const fs::path table = path("table"), cell = table / "cells" / "bc-ga-easy";
  for (const char* name : {"result.json", "state.json", "curve.json"}) EXPECT_TRUE(fs::exists(cell / name)) << name;
  int records = 0;
  for (const auto& e : fs::recursive_directory_iterator(table)) {
    const std::string name = e.path().filename().string();
    EXPECT_EQ(name.find(".tmp"), std::string::npos) << "temporary left behind: " << e.path();
    if (e.path().extension() == ".json") {
      ++records;
      EXPECT_TRUE(nlohmann::json::accept(read_text(e.path().string()))) << e.path() << " is not whole JSON";
    }
  }
  EXPECT_GE(records, 6);  // experiment, oracle row, accuracy; the cell's result, state, curve
  EXPECT_TRUE(nlohmann::json::parse(read_text((cell / "result.json").string())).contains("cell"));

  // A damaged record, hard-linked: the rerun scores the cell again and writes result.json
  // by rename, so the link still holds the damaged bytes. Likewise the table files.
  write_text(path("old-result"), "damaged");
  fs::remove(cell / "result.json");
  fs::create_hard_link(path("old-result"), cell / "result.json");
  for (const char* name : {"accuracy.md", "accuracy.csv", "accuracy.json", "learning_curve.png"})
    fs::create_hard_link(table / name, path(std::string("old-") + name));
  const reliability::Outcome rerun = run_cell("rerun");
  ASSERT_TRUE(rerun.exited(0)) << rerun.describe();
  EXPECT_EQ(read_text(path("old-result")), "damaged");
  EXPECT_TRUE(nlohmann::json::parse(read_text((cell / "result.json").string())).contains("cell"));
  EXPECT_EQ(fs::hard_link_count(cell / "result.json"), 1u);
  for (const char* name : {"accuracy.md", "accuracy.csv", "accuracy.json", "learning_curve.png"})
    EXPECT_EQ(fs::hard_link_count(table / name), 1u) << name << " was written in place";
  for (const auto& e : fs::recursive_directory_iterator(table))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

}  // namespace
}  // namespace raygate
