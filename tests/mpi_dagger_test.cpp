// `mpirun -np N raygate dagger`: the ranks split each round's episodes (one shard each) and
// train data-parallel; rank 0 evaluates and records the rounds. Round 1 (the oracle acting)
// holds one process's episodes, reruns at the same N are bit-identical, and a rank killed in
// round 2 stops the job, whose rerun resumes to the uninterrupted run's final weights.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "dataset/shard.hpp"
#include "train/checkpoint.hpp"
#include "tests/mpi_job_run.hpp"
#include "tests/scratch_test.hpp"

namespace raygate {
namespace {

namespace fs = std::filesystem;

class MpiDagger : public ScratchTest {
 protected:
  MpiDagger() : ScratchTest("mpi-dagger") {}
  // Two rounds of 20 small-frame episodes, one epoch each, MT evaluated on 10 episodes.
  std::string dagger(const std::string& out) {
    return std::string(RAYGATE_BINARY) +
           " dagger --mode easy --rounds 2 --episodes-per-round 20 --epochs 1 --width 80 --height 48 "
           "--eval-episodes 10 --threads 1 --quiet --out " + out;
  }
};

nlohmann::json state_of(const std::string& run) {
  std::ifstream in(run + "/state.json");
  return nlohmann::json::parse(in);
}

// Episode seed -> (length, outcome) of a round's shards.
std::map<uint64_t, std::pair<int, std::string>> episodes_of(const std::vector<std::string>& shards) {
  std::map<uint64_t, std::pair<int, std::string>> all;
  for (const std::string& path : shards) {
    const dataset::ShardReader reader(path);
    for (const dataset::EpisodeRecord& e : reader.episodes()) all[e.seed] = {e.length, e.outcome};
  }
  return all;
}

std::vector<std::string> round_shards(const nlohmann::json& round) {
  if (round.contains("shards")) return round.at("shards").get<std::vector<std::string>>();
  return {round.at("shard").get<std::string>()};
}

bool same_weights(const std::string& a, const std::string& b) {
  const train::Checkpoint x = train::load_checkpoint(a), y = train::load_checkpoint(b);
  if (x.parameters.size() != y.parameters.size()) return false;
  for (size_t i = 0; i < x.parameters.size(); ++i)
    if (x.parameters[i].values != y.parameters[i].values) return false;
  return true;
}

TEST_F(MpiDagger, RanksSplitTheRoundsAndRerunsAreBitIdentical) {
  ASSERT_EQ(run(dagger(path("one")), path("one.err")).exit_code, 0);
  for (const char* name : {"a", "b"}) {
    const Finished r = run(mpirun(2) + dagger(path(name)), path(name) + std::string(".err"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const nlohmann::json one = state_of(path("one")), two = state_of(path("a"));
  ASSERT_EQ(two.at("rounds").size(), 2u);
  EXPECT_TRUE(two.at("finished").get<bool>());
  for (const auto& round : two.at("rounds")) {
    EXPECT_EQ(round_shards(round).size(), 2u) << round.dump();
    EXPECT_TRUE(round.at("eval").contains("accuracy")) << "rank 0 evaluates every round";
  }
  // Round 1 is the oracle's alone: the same episodes as one process.
  EXPECT_EQ(episodes_of(round_shards(two["rounds"][0])), episodes_of(round_shards(one["rounds"][0])));
  EXPECT_EQ(two["rounds"][1].at("episodes").get<int>(), 20);
  EXPECT_TRUE(same_weights(path("a") + "/final.h5", path("b") + "/final.h5"));
}

TEST_F(MpiDagger, AKilledRankStopsTheJobAndARerunResumesToTheSameWeights) {
  ASSERT_EQ(run(mpirun(2) + dagger(path("straight")), path("straight.err")).exit_code, 0);
  const std::string out = path("killed");
  const int mpirun_pid = start_in_background(mpirun(2) + dagger(out), path("killed.err"));
  ASSERT_GT(mpirun_pid, 0);
  // Killed in round 2, once round 1 is recorded.
  const auto started = std::chrono::steady_clock::now();
  while (!fs::exists(out + "/state.json") && std::chrono::steady_clock::now() - started < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(fs::exists(out + "/state.json")) << "round 1 not recorded within 120 s";
  const int rank_pid = newest_rank(mpirun_pid, "raygate");
  ASSERT_GT(rank_pid, 0);
  ASSERT_EQ(::kill(rank_pid, SIGKILL), 0);
  const double seconds = seconds_until_gone(mpirun_pid, 30);
  ASSERT_GE(seconds, 0) << "mpirun still running 30 s after a rank was killed";
  EXPECT_LT(seconds, 10);
  EXPECT_FALSE(state_of(out).at("finished").get<bool>()) << "the run finished before the kill: nothing was tested";
  const Finished r = run(mpirun(2) + dagger(out), path("rerun.err"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(state_of(out).at("finished").get<bool>());
  EXPECT_TRUE(same_weights(path("straight") + "/final.h5", out + "/final.h5"));
}

}  // namespace
}  // namespace raygate
