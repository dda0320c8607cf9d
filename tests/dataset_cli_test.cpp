// `raygate info` and `raygate verify` end to end: the figures they print, exit codes, one
// line per shard, one error line (never an HDF5 stack) for bad files, and a writer's
// temporary ignored while it writes.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <set>

#include <nlohmann/json.hpp>

#include "tests/dataset_fixture.hpp"

namespace raygate::dataset {
namespace {

struct CommandRun {
  int exit_code = -1;
  std::string out, err;
};

CommandRun raygate(const std::string& args) {
  testing::ScratchDir tmp;
  const std::string command = std::string(RAYGATE_BINARY) + " " + args + " >" + (tmp / "out") + " 2>" + (tmp / "err");
  const int status = std::system(command.c_str());
  CommandRun r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  const auto out = testing::file_bytes(tmp / "out"), err = testing::file_bytes(tmp / "err");
  r.out.assign(out.begin(), out.end());
  r.err.assign(err.begin(), err.end());
  return r;
}

size_t lines(const std::string& s) { return size_t(std::count(s.begin(), s.end(), '\n')); }

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    a_ = testing::make_content(5, 41);
    b_ = testing::make_content(3, 42);
    testing::write_shard(dir_ / "a.h5", a_);
    testing::write_shard(dir_ / "b.h5", b_);
  }
  testing::ScratchDir dir_;
  testing::ShardContent a_, b_;
};

TEST_F(Cli, InfoJsonCountsEverything) {
  const CommandRun r = raygate("info --json " + dir_.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["shards"].size(), 2u);
  EXPECT_EQ(j["episodes"], 8);
  const uint64_t steps = a_.num_steps() + b_.num_steps();
  EXPECT_EQ(j["steps"], steps);
  uint64_t oracle[3] = {}, taken[3] = {}, learner = 0, successes = 0, easy = 0;
  std::set<int> instructions;
  for (const auto* c : {&a_, &b_}) {
    for (const auto& s : c->steps)
      for (const auto& st : s) {
        ++oracle[st.oracle_action];
        ++taken[st.action];
        learner += st.actor;
      }
    for (const auto& e : c->episodes) {
      successes += e.outcome == "success";
      easy += e.mode == "easy";
      instructions.insert(e.instruction_id);
    }
  }
  EXPECT_EQ(j["oracle_action_histogram"]["turn_left"], oracle[0]);
  EXPECT_EQ(j["oracle_action_histogram"]["forward"], oracle[2]);
  EXPECT_EQ(j["action_histogram"]["turn_right"], taken[1]);
  EXPECT_DOUBLE_EQ(j["actor_share"]["learner"].get<double>(), double(learner) / double(steps));
  EXPECT_EQ(j["instructions"], instructions.size());
  EXPECT_EQ(j["modes"].value("easy", 0), easy);
  EXPECT_DOUBLE_EQ(j["outcome_rates"].value("success", 0.0), double(successes) / 8);
  EXPECT_DOUBLE_EQ(j["mean_episode_length"].get<double>(), double(steps) / 8);
  const double raw = double(steps) * a_.meta.height * a_.meta.width * 3;
  EXPECT_EQ(j["raw_frame_bytes"], uint64_t(raw));
  EXPECT_GT(j["bytes_on_disk"].get<uint64_t>(), 0u);
  EXPECT_DOUBLE_EQ(j["disk_to_raw_ratio"].get<double>(), j["bytes_on_disk"].get<double>() / raw);
}

TEST_F(Cli, InfoTextNamesTheFigures) {
  const CommandRun r = raygate("info " + (dir_ / "a.h5"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* key : {"episodes", "steps", "oracle actions", "actions taken", "actor", "instructions", "modes",
                          "splits", "outcomes", "bytes on disk"})
    EXPECT_NE(r.out.find(key), std::string::npos) << key << " missing in\n" << r.out;
  EXPECT_NE(r.out.find("episodes              5"), std::string::npos) << r.out;
}

TEST_F(Cli, VerifyPrintsOneLinePerShardAndFailsOnAnyBadOne) {
  CommandRun r = raygate("verify --threads 2 " + dir_.path());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(lines(r.out), 2u) << r.out;
  EXPECT_EQ(r.out.rfind("ok   " + (dir_ / "a.h5"), 0), 0u) << r.out;

  auto bytes = testing::file_bytes(dir_ / "b.h5");
  testing::put_file_bytes(dir_ / "c.h5", std::vector<uint8_t>(bytes.begin(), bytes.begin() + long(bytes.size() / 2)));
  r = raygate("verify " + dir_.path());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(lines(r.out), 3u) << r.out;
  EXPECT_NE(r.out.find("BAD  " + (dir_ / "c.h5") + ": "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("truncated"), std::string::npos) << r.out;
  EXPECT_EQ(r.err, "raygate: error: 1 of 3 shards are bad\n");
}

TEST_F(Cli, BadFilesGiveOneErrorLine) {
  const std::string text = "not a shard\n";
  testing::put_file_bytes(dir_ / "text.h5", std::vector<uint8_t>(text.begin(), text.end()));
  for (const std::string& args : {"info " + (dir_ / "text.h5"), "info " + dir_.path(), "info " + (dir_ / "none.h5"),
                                 "verify " + (dir_ / "none"), "info " + (dir_ / "empty")}) {
    const CommandRun r = raygate(args);
    EXPECT_EQ(r.exit_code, 1) << args;
    EXPECT_EQ(lines(r.err), 1u) << args << ":\n" << r.err;
    EXPECT_EQ(r.err.rfind("raygate: error: ", 0), 0u) << r.err;
    EXPECT_EQ(r.err.find("HDF5-DIAG"), std::string::npos) << r.err;
  }
  EXPECT_NE(raygate("info " + (dir_ / "text.h5")).err.find("text.h5: not an HDF5 file"), std::string::npos);
}

TEST_F(Cli, ReadersIgnoreAShardBeingWritten) {
  const auto c = testing::make_content(2, 43);
  ShardWriter w(dir_ / "c.h5", c.meta);
  w.add_episode(c.episodes[0], c.steps[0], c.frames[0].data());
  CommandRun r = raygate("info --json " + dir_.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["shards"].size(), 2u);
  EXPECT_EQ(j["episodes"], 8);
  EXPECT_EQ(j["unfinished_temporaries"].size(), 1u);
  r = raygate("verify " + dir_.path());
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("note "), std::string::npos) << r.out;
  w.add_episode(c.episodes[1], c.steps[1], c.frames[1].data());
  w.commit();
  j = nlohmann::json::parse(raygate("info --json " + dir_.path()).out);
  EXPECT_EQ(j["shards"].size(), 3u);
  EXPECT_EQ(j["episodes"], 10);
  EXPECT_EQ(j["unfinished_temporaries"].size(), 0u);
}

}  // namespace
}  // namespace raygate::dataset
