// `mpirun -np N raygate generate`: the ranks split the episodes, each writes a shard of its
// own, and the folder holds exactly the episodes of a one-process run, bit for bit, for any
// N; a killed rank stops the job within seconds, and a rerun finishes it.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <thread>

#include "dataset/shard.hpp"
#include "tests/mpi_job_run.hpp"
#include "tests/scratch_test.hpp"

namespace raygate {
namespace {

namespace fs = std::filesystem;

std::string generate(const std::string& out, int episodes = 7, const std::string& size = "--width 64 --height 36") {
  return std::string(RAYGATE_BINARY) + " generate --mode medium --episodes " + std::to_string(episodes) +
         " --seed 5 " + size + " --threads 1 --quiet --out " + out;
}

// Every episode of a folder, by seed: its record, its step rows and its frames' bytes.
std::map<uint64_t, std::string> episodes_of(const std::string& dir) {
  std::map<uint64_t, std::string> all;
  for (const std::string& shard : dataset::list_shards(dir)) {
    const dataset::ShardReader r(shard);
    std::vector<uint8_t> frame(r.frame_bytes());
    for (const dataset::EpisodeRecord& e : r.episodes()) {
      std::ostringstream o;
      o << e.mode << e.split << e.instruction_id << e.instruction << e.target_object << e.target_slot << e.agent_x
        << e.agent_y << e.agent_heading << e.outcome << e.length << e.round << e.beta;
      for (const auto& obj : e.objects) o << obj.object_id << obj.x << obj.y;
      for (int32_t t : e.tokens) o << t << ',';
      for (uint64_t k = e.first_step; k < e.first_step + static_cast<uint64_t>(e.length); ++k) {
        const dataset::StepRecord& s = r.steps()[k];
        o << int(s.oracle_action) << int(s.action) << int(s.actor) << s.step;
        r.read_frame(k, frame.data());
        o.write(reinterpret_cast<const char*>(frame.data()), static_cast<std::streamsize>(frame.size()));
      }
      EXPECT_TRUE(all.emplace(e.seed, o.str()).second) << "seed " << e.seed << " twice in " << dir;
    }
  }
  return all;
}

class MpiGenerate : public ScratchTest {
 protected:
  MpiGenerate() : ScratchTest("mpi-generate") {}
};

TEST_F(MpiGenerate, AnyNumberOfRanksWritesTheEpisodesOfOneProcess) {
  const Finished one = run(generate(path("one")), path("one.err"));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const auto expected = episodes_of(path("one"));
  ASSERT_EQ(expected.size(), 7u);
  for (int n : {1, 2, 3}) {
    const std::string out = path("np" + std::to_string(n));
    const Finished r = run(mpirun(n) + generate(out), out + ".err");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(dataset::list_shards(out).size(), static_cast<size_t>(n));
    EXPECT_TRUE(episodes_of(out) == expected) << n << " ranks: other episodes than one process";
    const Finished verify = run(std::string(RAYGATE_BINARY) + " verify " + out, out + ".verify");
    EXPECT_EQ(verify.exit_code, 0) << verify.err;
  }
}

TEST_F(MpiGenerate, MoreRanksThanEpisodesLeavesTheSpareRanksIdle) {
  const Finished r = run(mpirun(3) + generate(path("two"), 2), path("two.err"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(dataset::list_shards(path("two")).size(), 2u);
  EXPECT_EQ(episodes_of(path("two")).size(), 2u);
}

TEST_F(MpiGenerate, AKilledRankStopsTheJobAndARerunFinishesIt) {
  // Full-size frames, so that the ranks are still recording when one is killed.
  const std::string full = "--width 300 --height 168";
  const Finished one = run(generate(path("one"), 2000, full), path("one.err"));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const std::string out = path("killed");
  const std::string command = mpirun(2) + generate(out, 2000, full);
  // mpirun in the background; the second rank to start is killed while it records.
  const int mpirun_pid = start_in_background(command, path("killed.err"));
  ASSERT_GT(mpirun_pid, 0);
  const auto started = std::chrono::steady_clock::now();
  while ((!fs::exists(out) || dataset::list_temporaries(out).empty()) &&
         std::chrono::steady_clock::now() - started < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_FALSE(dataset::list_temporaries(out).empty()) << "no rank started a shard within 60 s";
  const int rank_pid = newest_rank(mpirun_pid, "raygate");
  ASSERT_GT(rank_pid, 0) << "no rank of mpirun " << mpirun_pid << " found";
  ASSERT_EQ(::kill(rank_pid, SIGKILL), 0);
  // The job ends within seconds (mpirun kills the other rank), never hangs.
  const double seconds = seconds_until_gone(mpirun_pid, 30);
  ASSERT_GE(seconds, 0) << "mpirun still running 30 s after a rank was killed";
  EXPECT_LT(seconds, 10) << "the job took " << seconds << " s to stop";
  // mpirun names the rank and the cause in its report.
  const std::string err = read_text(path("killed.err"));
  EXPECT_NE(err.find("exited on signal 9"), std::string::npos) << err;
  // No shard that looks complete but is not; the rerun keeps what was written and ends with
  // a one-process run's episodes.
  for (const auto& entry : fs::directory_iterator(out)) {
    if (entry.path().extension() != ".h5") continue;
    EXPECT_NO_THROW(dataset::ShardReader{entry.path().string()}) << entry;
  }
  const Finished rerun = run(command, path("rerun.err"));
  ASSERT_EQ(rerun.exit_code, 0) << rerun.err;
  EXPECT_TRUE(episodes_of(out) == episodes_of(path("one")));
}

TEST_F(MpiGenerate, ACommandThatRunsAsOneProcessIsRefusedByEveryRank) {
  const Finished r = run(mpirun(2) + RAYGATE_BINARY + " info " + path("none"), path("info.err"), 60);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("raygate info runs as one process, not under mpirun (2 ranks)"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace raygate
