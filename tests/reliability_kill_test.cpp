// Kill -9 at seeded random moments of `raygate generate`, `train` and `dagger` (the real
// binary, as a child): every shard and checkpoint written before the kill keeps its bytes,
// every *.h5 left behind is whole (a shard that verifies or a checkpoint that loads), and
// the interrupted job, rerun or resumed, ends with exactly the result of an uninterrupted
// run (identical arrays; identical weights and optimiser state).
//
// The kill moments are stratified over the measured length of an uninterrupted run:
// kill i of n waits T * (i + u_i) / n with u_i from a fixed-seed generator (KillSchedule), so every phase
// (start-up, writing, committing, between epochs and rounds) is hit, reproducibly up to the
// machine's timing.
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "tests/reliability_compare.hpp"
#include "tests/reliability_process.hpp"

namespace raygate::reliability {
namespace {

constexpr const char* kWidth = "80";   // about the smallest frame the networks take (44x44)
constexpr const char* kHeight = "48";

// Kill i of n waits T * (i + u_i) / n. T starts as the reference run's length and drops to
// that of any run that ended before its kill: on a loaded machine (or under the sanitizers)
// the reference can take twice as long as the runs after it, and the later kills would
// all land after the end.
class KillSchedule {
 public:
  KillSchedule(int n, double seconds, uint32_t seed) : seconds_(seconds) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < n; ++i) fractions_.push_back((i + u(rng)) / n);
  }
  double delay(int i) const { return seconds_ * fractions_[size_t(i)]; }
  void ended_before_its_kill(double seconds) { seconds_ = std::min(seconds_, seconds); }

 private:
  double seconds_;
  std::vector<double> fractions_;
};

std::vector<std::string> generate_args(const std::string& out, int episodes, int seed) {
  return {"generate", "--mode", "medium", "--episodes", std::to_string(episodes), "--seed", std::to_string(seed),
          "--out", out, "--width", kWidth, "--height", kHeight, "--threads", "1", "--batch", "4", "--quiet"};
}

// Where a kill landed, for the figures.
struct KillTally {
  int kills = 0, mid_run = 0, files_checked = 0, lost = 0;
  int stale_temporaries = 0;  // left by killed writers after the rerun (not shards: never listed)
  std::map<std::string, int> phases;
  nlohmann::json to_json() const {
    return {{"mid_run", mid_run}, {"phases", phases}, {"stale_temporaries_after_rerun", stale_temporaries}};
  }
};

// Every *.h5 under dir is whole; every earlier file keeps its digest. Counts into tally.
void expect_nothing_lost(const std::string& dir, const std::map<std::string, Digest>& before, KillTally& tally,
                         const std::string& when) {
  for (const auto& [path, d] : before) {
    ++tally.files_checked;
    const bool same = fs::exists(path) && digest(path) == d;
    if (!same) ++tally.lost;
    EXPECT_TRUE(same) << path << " changed or vanished " << when;
  }
  for (const auto& path : files_ending(dir, ".h5")) {
    ++tally.files_checked;
    const std::string problem = whole_file_problem(path);
    if (!problem.empty()) ++tally.lost;
    EXPECT_EQ(problem, "") << path << " looks complete but is not, " << when;
  }
}

TEST(KillGenerate, EarlierShardsIntactNoPartialShardRerunMatches) {
  Scratch s("kill-generate");
  const int kEpisodes = 120, kSeed = 21, kKills = 10;
  // The shard an uninterrupted run writes, and one from an earlier run to keep intact.
  const Outcome ref = run(generate_args(s / "ref", kEpisodes, kSeed), s / "ref");
  ASSERT_TRUE(ref.exited(0)) << ref.describe();
  const auto ref_shards = files_ending(s / "ref", ".h5");
  ASSERT_EQ(ref_shards.size(), 1u);
  const std::string shard_name = fs::path(ref_shards[0]).filename().string();
  ASSERT_TRUE(run(generate_args(s / "earlier", 6, kSeed + 1), s / "earlier").exited(0));
  const std::string earlier = files_ending(s / "earlier", ".h5").at(0);

  KillTally tally;
  KillSchedule schedule(kKills, ref.seconds, 1001);
  for (int i = 0; i < kKills; ++i) {
    SCOPED_TRACE("kill " + std::to_string(i) + " after " + std::to_string(schedule.delay(i)) + " s");
    const std::string dir = s / ("k" + std::to_string(i));
    fs::create_directories(dir);
    fs::copy_file(earlier, dir + "/" + fs::path(earlier).filename().string());
    const auto before = digest_tree(dir);

    Child child(generate_args(dir, kEpisodes, kSeed), s / ("k" + std::to_string(i)));
    sleep_unless_finished(child, schedule.delay(i));
    const bool had_temp = !files_containing(dir, ".tmp-").empty();
    child.kill9();
    const Outcome killed = child.wait();
    const bool done = killed.signal != SIGKILL;  // it may end between the last look and the kill
    if (done) schedule.ended_before_its_kill(killed.seconds);
    ++tally.kills;
    tally.mid_run += !done;
    const bool committed = fs::exists(dir + "/" + shard_name);
    ++tally.phases[done ? "after exit" : committed ? "after commit" : had_temp ? "while writing" : "before writing"];
    EXPECT_TRUE(killed.signal == SIGKILL || killed.exited(0)) << killed.describe();

    expect_nothing_lost(dir, before, tally, "after the kill");
    for (const auto& shard : dataset::list_shards(dir)) EXPECT_EQ(shard.find(".tmp-"), std::string::npos);
    const Outcome check = run({"verify", dir}, dir + "-verify");
    EXPECT_TRUE(check.exited(0)) << check.describe();

    // Rerun: writes the shard (or refuses, when the killed run had committed it).
    const Outcome rerun = run(generate_args(dir, kEpisodes, kSeed), dir + "-rerun");
    if (committed)
      EXPECT_NE(rerun.err.find("already exists"), std::string::npos) << rerun.describe();
    else
      EXPECT_TRUE(rerun.exited(0)) << rerun.describe();
    EXPECT_EQ(shard_difference(dir + "/" + shard_name, ref_shards[0]), "");
    expect_nothing_lost(dir, before, tally, "after the rerun");
    tally.stale_temporaries += int(files_containing(dir, ".tmp").size());
  }
  report_figure("kill", "kill -9", "generate", tally.kills, tally.files_checked, tally.lost, tally.to_json());
  EXPECT_GE(tally.mid_run, kKills / 2) << "most kills should land while the run is going";
}

std::vector<std::string> train_args(const std::string& data, const std::string& out) {
  return {"train", "--data", data, "--model", "ga", "--epochs", "3", "--batch", "16", "--threads", "1",
          "--seed", "7", "--val-fraction", "0.2", "--out", out, "--quiet"};
}

TEST(KillTrain, CheckpointsIntactAndResumeGivesTheSameWeights) {
  Scratch s("kill-train");
  const int kKills = 9;
  ASSERT_TRUE(run(generate_args(s / "data", 24, 31), s / "gen").exited(0));
  const auto data_before = digest_tree(s / "data");
  const Outcome ref = run(train_args(s / "data", s / "ref.h5"), s / "ref");
  ASSERT_TRUE(ref.exited(0)) << ref.describe();
  // An earlier run's checkpoint in the same folder, to keep intact.
  ASSERT_TRUE(run({"train", "--data", s / "data", "--model", "concat", "--epochs", "0", "--threads", "1", "--out",
                   s / "earlier.h5", "--quiet"},
                  s / "earlier")
                  .exited(0));

  KillTally tally;
  KillSchedule schedule(kKills, ref.seconds, 2002);
  for (int i = 0; i < kKills; ++i) {
    SCOPED_TRACE("kill " + std::to_string(i) + " after " + std::to_string(schedule.delay(i)) + " s");
    const std::string dir = s / ("k" + std::to_string(i)), ckpt = dir + "/ckpt.h5";
    fs::create_directories(dir);
    fs::copy_file(s / "earlier.h5", dir + "/earlier.h5");
    auto before = digest_tree(dir);

    Child child(train_args(s / "data", ckpt), dir + "-train");
    sleep_unless_finished(child, schedule.delay(i));
    // The checkpoint as it is just before the kill: it must survive, or be replaced by a
    // later whole one.
    int epoch_before = -1;
    Digest ckpt_before;
    if (fs::exists(ckpt)) {
      try {
        // Digest and epoch of the same file: the trainer may rename a newer one into place
        // between the two reads (then the pair would not match any one file), so read the
        // digest again and retry until it did not change.
        for (bool same = false; !same;) {
          ckpt_before = digest(ckpt);
          epoch_before = train::load_checkpoint_header(ckpt).epoch;
          same = digest(ckpt) == ckpt_before;
        }
      } catch (const std::exception& e) {
        ADD_FAILURE() << "a reader saw a partial checkpoint while training ran: " << e.what();
      }
    }
    child.kill9();
    const Outcome killed = child.wait();
    const bool done = killed.signal != SIGKILL;  // it may end between the last look and the kill
    if (done) schedule.ended_before_its_kill(killed.seconds);
    ++tally.kills;
    tally.mid_run += !done;
    ++tally.phases[done ? "after exit" : epoch_before < 0 ? "before the first checkpoint"
                                                          : "after epoch " + std::to_string(epoch_before)];
    EXPECT_TRUE(killed.signal == SIGKILL || killed.exited(0)) << killed.describe();

    expect_nothing_lost(dir, before, tally, "after the kill");
    expect_nothing_lost(s / "data", data_before, tally, "after the kill");
    if (epoch_before >= 0) {
      ++tally.files_checked;
      const bool kept = fs::exists(ckpt) && (digest(ckpt) == ckpt_before ||
                                             train::load_checkpoint_header(ckpt).epoch > epoch_before);
      tally.lost += !kept;
      EXPECT_TRUE(kept) << "the epoch-" << epoch_before << " checkpoint was lost";
    }

    const Outcome again = fs::exists(ckpt) ? run({"train", "--resume", ckpt, "--quiet"}, dir + "-resume")
                                           : run(train_args(s / "data", ckpt), dir + "-rerun");
    EXPECT_TRUE(again.exited(0)) << again.describe();
    EXPECT_EQ(checkpoint_difference(ckpt, s / "ref.h5"), "") << again.describe();
    before.erase(ckpt);
    expect_nothing_lost(dir, before, tally, "after the resume");
    tally.stale_temporaries += int(files_containing(dir, ".tmp").size());
  }
  report_figure("kill", "kill -9", "train", tally.kills, tally.files_checked, tally.lost, tally.to_json());
  EXPECT_GE(tally.mid_run, kKills / 2);
}

std::vector<std::string> dagger_args(const std::string& out) {
  return {"dagger", "--algo", "dagger", "--model", "ga", "--mode", "easy", "--rounds", "3",
          "--episodes-per-round", "8", "--epochs", "2", "--seed", "5", "--threads", "1", "--eval-episodes", "4",
          "--batch", "16", "--width", kWidth, "--height", kHeight, "--out", out, "--quiet"};
}

// The finished rounds' shards and checkpoints per the run's state file, and every shard.
std::map<std::string, Digest> dagger_snapshot(const std::string& run_dir, int* finished_rounds) {
  std::map<std::string, Digest> out = digest_tree(run_dir + "/data");
  *finished_rounds = 0;
  const std::string state = run_dir + "/state.json";
  if (!fs::exists(state)) return out;
  const auto j = nlohmann::json::parse(read_text(state));  // written atomically: always whole
  for (const auto& r : j.at("rounds")) {
    ++*finished_rounds;
    for (const char* key : {"shard", "checkpoint"}) {
      const std::string p = r.at(key).get<std::string>();
      out[p] = digest(p);
    }
  }
  return out;
}

TEST(KillDagger, FinishedRoundsIntactAndResumeGivesTheSameFinalWeights) {
  Scratch s("kill-dagger");
  const int kKills = 9;
  const Outcome ref = run(dagger_args(s / "ref"), s / "ref");
  ASSERT_TRUE(ref.exited(0)) << ref.describe();
  const auto ref_shards = files_ending(s / "ref/data", ".h5");
  ASSERT_EQ(ref_shards.size(), 3u);

  KillTally tally;
  KillSchedule schedule(kKills, ref.seconds, 3003);
  for (int i = 0; i < kKills; ++i) {
    SCOPED_TRACE("kill " + std::to_string(i) + " after " + std::to_string(schedule.delay(i)) + " s");
    const std::string dir = s / ("k" + std::to_string(i));
    Child child(dagger_args(dir), dir + "-dagger");
    sleep_unless_finished(child, schedule.delay(i));
    int finished = 0;
    std::map<std::string, Digest> before;
    try {
      before = dagger_snapshot(dir, &finished);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "a reader saw a partial file while dagger ran: " << e.what();
    }
    child.kill9();
    const Outcome killed = child.wait();
    const bool done = killed.signal != SIGKILL;  // it may end between the last look and the kill
    if (done) schedule.ended_before_its_kill(killed.seconds);
    ++tally.kills;
    tally.mid_run += !done;
    ++tally.phases[done ? "after exit" : "after " + std::to_string(finished) + " finished rounds"];
    EXPECT_TRUE(killed.signal == SIGKILL || killed.exited(0)) << killed.describe();

    expect_nothing_lost(dir, before, tally, "after the kill");
    const Outcome again = run(dagger_args(dir), dir + "-resume");
    EXPECT_TRUE(again.exited(0)) << again.describe();
    EXPECT_EQ(checkpoint_difference(dir + "/final.h5", s / "ref/final.h5"), "") << again.describe();
    for (const auto& ref_shard : ref_shards)
      EXPECT_EQ(shard_difference(dir + "/data/" + fs::path(ref_shard).filename().string(), ref_shard), "");
    expect_nothing_lost(dir, before, tally, "after the resume");
    tally.stale_temporaries += int(files_containing(dir, ".tmp").size());
  }
  report_figure("kill", "kill -9", "dagger", tally.kills, tally.files_checked, tally.lost, tally.to_json());
  EXPECT_GE(tally.mid_run, kKills / 2);
}

}  // namespace
}  // namespace raygate::reliability
