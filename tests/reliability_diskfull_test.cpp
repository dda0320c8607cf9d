// Write errors: the disk fills up (a 1 MiB tmpfs, ENOSPC) or a file may not grow (RLIMIT_FSIZE
// set in the child, SIGXFSZ ignored, so write() fails with EFBIG) while `raygate generate`,
// `train`, `predict` and `dagger` write. Each must stop with one line naming the file and
// the reason, exit non-zero without a signal, remove its temporary file, and leave every
// earlier file as it was; a rerun with room resumes to the uninterrupted result.
#include <gtest/gtest.h>
#include <sys/mount.h>

#include "tests/reliability_compare.hpp"
#include "tests/reliability_process.hpp"
#include "tests/requirement.hpp"

namespace raygate::reliability {
namespace {

std::vector<std::string> generate_args(const std::string& out, int episodes, int seed) {
  return {"generate", "--mode", "easy", "--episodes", std::to_string(episodes), "--seed", std::to_string(seed), "--out",
          out, "--width", "80", "--height", "48", "--threads", "1", "--quiet"};
}

std::vector<std::string> train_args(const std::string& data, const std::string& out) {
  return {"train", "--data", data, "--model", "ga", "--epochs", "1", "--batch", "16", "--threads", "1", "--out", out,
          "--quiet"};
}

std::vector<std::string> dagger_args(const std::string& out) {
  return {"dagger", "--algo", "dagger", "--model", "ga", "--rounds", "2", "--episodes-per-round", "6", "--epochs", "1",
          "--seed", "9", "--threads", "1", "--eval-episodes", "2", "--width", "80", "--height", "48", "--out", out,
          "--quiet"};
}

// What every failed write must leave: nothing changed among `before`, no temporary, every
// *.h5 whole. Counts into the figures.
struct Tally {
  int faults = 0, files_checked = 0, lost = 0;
  void expect_clean(const std::string& dir, const std::map<std::string, Digest>& before) {
    for (const auto& [path, d] : before) {
      ++files_checked;
      const bool same = fs::exists(path) && digest(path) == d;
      lost += !same;
      EXPECT_TRUE(same) << path << " was damaged by a failed write";
    }
    for (const auto& path : files_ending(dir, ".h5")) {
      ++files_checked;
      const std::string problem = whole_file_problem(path);
      lost += !problem.empty();
      EXPECT_EQ(problem, "") << path;
    }
    const auto temps = files_containing(dir, ".tmp");
    EXPECT_TRUE(temps.empty()) << "temporary left behind: " << temps.front();
  }
};

// The write error named in the one line: EFBIG's or ENOSPC's text, or the commands' own
// "disk full?" hint.
bool names_a_write_error(const Outcome& o) {
  for (const char* reason : {"File too large", "No space left", "disk full"})
    if (o.err.find(reason) != std::string::npos) return true;
  return false;
}

// Data and an earlier checkpoint to protect, made once per test.
struct Inputs {
  Scratch dir{"diskfull"};
  std::string data = dir / "data", earlier_ckpt = dir / "earlier.h5";
  Inputs() {
    const auto o = run_all({generate_args(data, 6, 51)}, dir / "gen");
    if (!o[0].exited(0)) throw std::runtime_error(o[0].describe());
    const Outcome t = run(train_args(data, earlier_ckpt), dir / "train");
    if (!t.exited(0)) throw std::runtime_error(t.describe());
  }
};

TEST(FileSizeLimit, EveryWriterFailsCleanlyAndNothingEarlierIsDamaged) {
  Inputs s;
  Tally tally;
  const std::string shard = files_ending(s.data, ".h5").at(0);
  const ChildLimits limit{300 * 1024};  // more than the earlier shard, less than a new one or a checkpoint

  {  // generate: a second shard into a folder that has one
    SCOPED_TRACE("generate");
    const auto before = digest_tree(s.data);
    const Outcome o = run(generate_args(s.data, 150, 52), s.dir / "gen-limited", limit);
    ++tally.faults;
    EXPECT_ONE_LINE_ERROR(o, s.data);
    EXPECT_TRUE(names_a_write_error(o)) << o.describe();
    tally.expect_clean(s.data, before);
    EXPECT_EQ(files_ending(s.data, ".h5").size(), 1u) << "no new shard after a failed write";
    EXPECT_TRUE(run({"verify", s.data}, s.dir / "verify").exited(0));
  }
  {  // train: the checkpoint at --out already holds an earlier run's; it must survive
    SCOPED_TRACE("train");
    const std::string dir = s.dir / "ckpts", out = dir + "/model.h5";
    fs::create_directories(dir);
    fs::copy_file(s.earlier_ckpt, out);
    const auto before = digest_tree(dir);
    const Outcome o = run(train_args(s.data, out), s.dir / "train-limited", limit);
    ++tally.faults;
    EXPECT_ONE_LINE_ERROR(o, out);
    EXPECT_TRUE(names_a_write_error(o)) << o.describe();
    tally.expect_clean(dir, before);
  }
  {  // predict: no partial predictions file
    SCOPED_TRACE("predict");
    const std::string dir = s.dir / "preds", out = dir + "/preds.h5";
    fs::create_directories(dir);
    const Outcome o = run({"predict", "--checkpoint", s.earlier_ckpt, "--data", s.data, "--out", out, "--threads", "1",
                           "--quiet"},
                          s.dir / "predict-limited", ChildLimits{2048});
    ++tally.faults;
    EXPECT_ONE_LINE_ERROR(o, out);
    tally.expect_clean(dir, {});
    EXPECT_FALSE(fs::exists(out));
  }
  {  // dagger: round 1's shard fits, its checkpoint does not; a rerun with room resumes
    SCOPED_TRACE("dagger");
    const std::string run_dir = s.dir / "run", ref_dir = s.dir / "ref";
    const Outcome o = run(dagger_args(run_dir), s.dir / "dagger-limited", limit);
    ++tally.faults;
    EXPECT_ONE_LINE_ERROR(o, run_dir);
    EXPECT_TRUE(names_a_write_error(o)) << o.describe();
    const auto before = digest_tree(run_dir);
    tally.expect_clean(run_dir, {});
    EXPECT_FALSE(fs::exists(run_dir + "/state.json")) << "no round may be marked finished";
    const auto resumed = run_all({dagger_args(run_dir), dagger_args(ref_dir)}, s.dir / "dagger", 2);
    EXPECT_TRUE(resumed[0].exited(0)) << resumed[0].describe();
    ASSERT_TRUE(resumed[1].exited(0)) << resumed[1].describe();
    EXPECT_EQ(checkpoint_difference(run_dir + "/final.h5", ref_dir + "/final.h5"), "");
    for (const auto& [path, d] : before) {
      ++tally.files_checked;
      const bool same = digest(path) == d;
      tally.lost += !same;
      EXPECT_TRUE(same) << path << ": the shard kept from the failed run changed on resume";
    }
  }
  EXPECT_EQ(digest(shard), digest_tree(s.data).at(shard));
  report_figure("diskfull", "write-error", "RLIMIT_FSIZE (EFBIG): generate, train, predict, dagger", tally.faults,
                tally.files_checked, tally.lost);
}

// A tmpfs of 1 MiB, mounted for the test (needs root: skipped where mounting is refused,
// failed under CI=true, which runs as root).
class SmallDisk {
 public:
  explicit SmallDisk(const std::string& path) : path_(path) {
    fs::create_directories(path_);
    mounted_ = ::mount("tmpfs", path_.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, "size=1m,mode=0755") == 0;
  }
  ~SmallDisk() {
    if (mounted_) ::umount2(path_.c_str(), MNT_DETACH);
  }
  bool mounted() const { return mounted_; }

 private:
  std::string path_;
  bool mounted_ = false;
};

TEST(FullDisk, WritersFailCleanlyOnATinyTmpfs) {
  Inputs s;
  SmallDisk disk(s.dir / "disk");
  RAYGATE_REQUIRE(disk.mounted(), "cannot mount a tmpfs here (needs root)");
  Tally tally;
  const std::string dir = s.dir / "disk/data";
  fs::create_directories(dir);
  const std::string shard = files_ending(s.data, ".h5").at(0);
  fs::copy_file(shard, dir + "/" + fs::path(shard).filename().string());
  const auto before = digest_tree(dir);
  {
    SCOPED_TRACE("generate");
    const Outcome o = run(generate_args(dir, 400, 53), s.dir / "gen-full");
    ++tally.faults;
    EXPECT_ONE_LINE_ERROR(o, dir);
    EXPECT_TRUE(names_a_write_error(o)) << o.describe();
    tally.expect_clean(dir, before);
  }
  {
    SCOPED_TRACE("train");
    const std::string out = s.dir / "disk/model.h5";
    const Outcome o = run(train_args(s.data, out), s.dir / "train-full");
    ++tally.faults;
    EXPECT_ONE_LINE_ERROR(o, out);
    EXPECT_TRUE(names_a_write_error(o)) << o.describe();
    tally.expect_clean(s.dir / "disk", before);
    EXPECT_FALSE(fs::exists(out));
  }
  {  // the disk is whole again once the failed writers have gone: a small shard still fits
    const Outcome o = run(generate_args(dir, 3, 54), s.dir / "gen-fits");
    EXPECT_TRUE(o.exited(0)) << o.describe() << " (space of failed writes not given back?)";
  }
  report_figure("diskfull", "write-error", "1 MiB tmpfs (ENOSPC): generate, train", tally.faults, tally.files_checked,
                tally.lost);
}

}  // namespace
}  // namespace raygate::reliability
