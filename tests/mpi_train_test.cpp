// `mpirun -np N raygate train`: data-parallel training. The ranks split every batch, sum
// their gradients, and take the same optimiser step; one step matches one process within
// float rounding, reruns at the same N are bit-identical, --resume under mpirun gives the
// uninterrupted run's weights, and a rank that dies, runs other options or ends with other
// weights stops the job with a line naming it.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "train/checkpoint.hpp"
#include "tests/mpi_job_run.hpp"
#include "tests/weights_difference.hpp"
#include "tests/scratch_test.hpp"

namespace raygate {
namespace {

namespace fs = std::filesystem;

class MpiTrain : public ScratchTest {
 protected:
  MpiTrain() : ScratchTest("mpi-train") {}
  void SetUp() override {
    ScratchTest::SetUp();
    // 40 easy episodes (about 220 states) of small frames: a fast network with every
    // default setting (mirror, relabelling, 4 instructions per frame) switched on.
    const Finished g = run(std::string(RAYGATE_BINARY) +
                               " generate --mode easy --episodes 40 --seed 3 --width 80 --height 48 --threads 1 "
                               "--quiet --out " + data(),
                           path("generate.err"));
    ASSERT_EQ(g.exit_code, 0) << g.err;
  }
  std::string data() { return path("data"); }
  std::string train(const std::string& out, const std::string& flags) {
    return std::string(RAYGATE_BINARY) + " train --data " + data() + " --threads 1 --quiet --out " + out + " " + flags;
  }
};

std::vector<double> train_losses(const std::string& checkpoint) {
  const nlohmann::json state = nlohmann::json::parse(train::load_checkpoint_header(checkpoint).trainer_state_json);
  std::vector<double> out;
  for (const auto& e : state.at("history")) out.push_back(e.at("train_loss").get<double>());
  return out;
}

TEST_F(MpiTrain, OneStepOnAnyNumberOfRanksMatchesOneProcess) {
  // A batch larger than the data: one optimiser step over every state.
  const std::string step = "--epochs 1 --batch 512";
  ASSERT_EQ(run(train(path("one.h5"), step), path("one.err")).exit_code, 0);
  for (int n : {2, 3}) {
    const std::string out = path("np" + std::to_string(n) + ".h5");
    const Finished r = run(mpirun(n) + train(out, step), out + ".err");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_LT(max_difference(path("one.h5"), out), 1e-5) << n << " ranks";
    EXPECT_NEAR(train_losses(out).at(0), train_losses(path("one.h5")).at(0), 1e-6) << n << " ranks";
  }
}

TEST_F(MpiTrain, RerunsAtTheSameRankCountAreBitIdenticalAndTrackOneProcess) {
  const std::string two_epochs = "--epochs 2";
  ASSERT_EQ(run(train(path("one.h5"), two_epochs), path("one.err")).exit_code, 0);
  for (const char* name : {"a.h5", "b.h5"}) {
    const Finished r = run(mpirun(2) + train(path(name), two_epochs), path(name) + ".err");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  EXPECT_EQ(max_difference(path("a.h5"), path("b.h5")), 0.0);
  // 52 steps later the weights differ by more than rounding (RMSProp divides by running
  // gradient scales), but the run is the same run: its losses agree to 3 decimals.
  const std::vector<double> one = train_losses(path("one.h5")), two = train_losses(path("a.h5"));
  ASSERT_EQ(one.size(), 2u);
  ASSERT_EQ(two.size(), 2u);
  for (size_t e = 0; e < 2; ++e) EXPECT_NEAR(two[e], one[e], 1e-3 * one[e]) << "epoch " << e + 1;
}

TEST_F(MpiTrain, ResumeUnderMpirunGivesTheUninterruptedWeights) {
  ASSERT_EQ(run(mpirun(2) + train(path("straight.h5"), "--epochs 2"), path("straight.err")).exit_code, 0);
  ASSERT_EQ(run(mpirun(2) + train(path("resumed.h5"), "--epochs 1"), path("first.err")).exit_code, 0);
  const Finished r = run(mpirun(2) + std::string(RAYGATE_BINARY) + " train --resume " + path("resumed.h5") +
                             " --epochs 2 --quiet",
                         path("resume.err"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(max_difference(path("straight.h5"), path("resumed.h5")), 0.0);
}

TEST_F(MpiTrain, AKilledRankStopsTheJobAndAResumeEndsWithTheUninterruptedWeights) {
  ASSERT_EQ(run(mpirun(2) + train(path("straight.h5"), "--epochs 6"), path("straight.err")).exit_code, 0);
  const std::string out = path("killed.h5");
  const int mpirun_pid = start_in_background(mpirun(2) + train(out, "--epochs 6"), path("killed.err"));
  ASSERT_GT(mpirun_pid, 0);
  // Killed once the checkpoint of epoch 1 is in place.
  const auto started = std::chrono::steady_clock::now();
  auto epochs_done = [&] {
    try {
      return train::load_checkpoint_header(out).epoch;
    } catch (const std::exception&) {
      return -1;
    }
  };
  while (epochs_done() < 1 && std::chrono::steady_clock::now() - started < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_GE(epochs_done(), 1) << "no checkpoint of epoch 1 within 60 s";
  const int rank_pid = newest_rank(mpirun_pid, "raygate");
  ASSERT_GT(rank_pid, 0);
  ASSERT_EQ(::kill(rank_pid, SIGKILL), 0);
  const double seconds = seconds_until_gone(mpirun_pid, 30);
  ASSERT_GE(seconds, 0) << "mpirun still running 30 s after a rank was killed";
  EXPECT_LT(seconds, 10);
  EXPECT_NE(read_text(path("killed.err")).find("exited on signal 9"), std::string::npos) << read_text(path("killed.err"));
  const int kept = epochs_done();
  ASSERT_GE(kept, 1) << "the checkpoint of a finished epoch was lost";
  EXPECT_LT(kept, 6) << "the job finished before the kill: nothing was tested";
  const Finished r = run(mpirun(2) + std::string(RAYGATE_BINARY) + " train --resume " + out + " --quiet",
                         path("resume.err"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(max_difference(path("straight.h5"), out), 0.0);
}

TEST_F(MpiTrain, ARankWithOtherOptionsStopsTheJobNamingIt) {
  // mpirun's MPMD form gives each rank its own command line.
  const std::string r0 = train(path("mixed.h5"), "--epochs 1"), r1 = train(path("mixed.h5"), "--epochs 1 --lr 5e-4");
  const Finished r = run(mpirun(1) + r0 + " : -np 1 " + r1, path("mixed.err"), 60);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("rank 1 runs other training options or data than rank 0"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(path("mixed.h5")));
}

TEST_F(MpiTrain, ARankWhoseWeightsDriftStopsTheJobNamingIt) {
  const Finished r = run(mpirun(2) + RAYGATE_TRAIN_DRIVER + " " + data() + " " + path("drift.h5") + " 1",
                         path("drift.err"), 60);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("the weights of rank 1 after epoch 1 differ from rank 0's"), std::string::npos) << r.err;
  // Rank 0 had not written epoch 1: the file keeps the initial checkpoint.
  EXPECT_EQ(train::load_checkpoint_header(path("drift.h5")).epoch, 0);
}

// `raygate bench scale` runs each job both ways and reports what it measured (the figures
// themselves are for an idle machine, not for a test).
TEST(MpiBenchScale, ReportsBothRunsOfEachJob) {
  const ScratchDir scratch("mpi-bench-scale");
  const std::string out = scratch / "bench.json";
  const Finished r = run("sh -c '" + std::string(RAYGATE_BINARY) +
                             " bench scale --generate-episodes 4 --train-episodes 4 --batch 8 --json > " + out + "'",
                         out + ".err", 300);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_text(out));
  EXPECT_GT(j["generate"]["frames"].get<int>(), 0);
  EXPECT_EQ(j["generate"]["mpi"]["ranks"], 2);
  EXPECT_EQ(j["generate"]["one_process"]["threads"], 2);
  EXPECT_GT(j["train"]["states"].get<int>(), 0);
  EXPECT_GT(j["train"]["steps"].get<int>(), 0);
  for (const char* job : {"generate", "train"})
    for (const char* way : {"one_process", "mpi"}) EXPECT_GT(j[job][way]["rate"].get<double>(), 0) << job << way;
  EXPECT_GT(j["train"]["mpi"]["allreduce_seconds"].get<double>(), 0);
  EXPECT_EQ(j["train"]["one_process"]["allreduce_seconds"].get<double>(), 0);
}

}  // namespace
}  // namespace raygate
