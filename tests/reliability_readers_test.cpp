// Readers beside a writer: while `raygate generate` adds a shard to a folder (and `dagger`
// adds round shards, and `train` rewrites its checkpoint every epoch), readers of the same
// folder, in this process (list_shards, ShardReader, verify_shard, load_checkpoint) and as
// `raygate info` / `raygate verify` children, only ever see complete files: every shard
// they list opens and verifies, and the counts are those of whole shards.
#include <gtest/gtest.h>

#include <set>

#include "tests/reliability_compare.hpp"
#include "tests/reliability_process.hpp"

namespace raygate::reliability {
namespace {

std::vector<std::string> generate_args(const std::string& out, int episodes, int seed) {
  return {"generate", "--mode", "hard", "--episodes", std::to_string(episodes), "--seed", std::to_string(seed), "--out",
          out, "--width", "80", "--height", "48", "--threads", "1", "--batch", "4", "--quiet"};
}

// Reads a folder every way a user can while `writer` runs; returns the number of reads.
// `allowed_episodes`: the totals a reader may see (sums over whole shards).
struct ReadTally {
  int in_process = 0, children = 0, bad = 0;
  std::set<size_t> shard_counts;
};

// `raygate info --json` and `raygate verify` of the folder: both succeed (or find no shard
// yet), and info counts whole shards only.
void check_children(std::vector<std::unique_ptr<Child>>& children, const std::set<size_t>& allowed_episodes,
                    ReadTally& t) {
  const Outcome info = children[0]->wait(), verify = children[1]->wait();
  children.clear();
  t.children += 2;
  for (const Outcome* r : {&info, &verify}) {
    const bool ok = r->exited(0) || (r->signal == 0 && r->err.find("no shard") != std::string::npos);
    if (!ok) ++t.bad;
    EXPECT_TRUE(ok) << r->describe();
    EXPECT_EQ((r->out + r->err).find("HDF5-DIAG"), std::string::npos);
  }
  if (info.exited(0)) {
    const size_t episodes = nlohmann::json::parse(info.out).at("episodes").get<size_t>();
    if (!allowed_episodes.count(episodes)) ++t.bad;
    EXPECT_TRUE(allowed_episodes.count(episodes)) << "raygate info saw " << episodes << " episodes";
  }
}

void read_while_running(Child& writer, const std::string& dir, const std::set<size_t>& allowed_episodes,
                        const std::string& logs, ReadTally& t) {
  std::vector<std::unique_ptr<Child>> children;  // info and verify, running beside the reads here
  while (!writer.finished()) {
    if (children.empty() && fs::exists(dir)) {
      const std::string stem = logs + "-" + std::to_string(t.children);
      children.push_back(std::make_unique<Child>(std::vector<std::string>{"info", dir, "--json"}, stem + "-info"));
      children.push_back(std::make_unique<Child>(std::vector<std::string>{"verify", dir}, stem + "-verify"));
    }
    // In this process: list, open, verify (chunk checksums) every listed shard.
    try {
      if (fs::exists(dir)) {
        const auto shards = dataset::list_shards(dir);
        size_t episodes = 0;
        for (const auto& s : shards) {
          EXPECT_EQ(s.find(".tmp"), std::string::npos) << "a temporary was listed as a shard: " << s;
          const dataset::ShardReader r(s);
          episodes += r.episodes().size();
          const auto v = dataset::verify_shard(s, {1, false});
          if (!v.ok) ++t.bad;
          EXPECT_TRUE(v.ok) << v.problem;
        }
        t.shard_counts.insert(shards.size());
        if (!allowed_episodes.count(episodes)) ++t.bad;
        EXPECT_TRUE(allowed_episodes.count(episodes)) << episodes << " episodes seen: part of a shard";
        ++t.in_process;
      }
    } catch (const dataset::DatasetError& e) {
      // "no shards" before the writer's first commit is fine; anything else is not.
      const std::string msg = e.what();
      if (msg.find("no shard") == std::string::npos && msg.find("does not exist") == std::string::npos) {
        ++t.bad;
        ADD_FAILURE() << "reader failed while a writer ran: " << msg;
      }
    }
    if (!children.empty() && children[0]->finished() && children[1]->finished())
      check_children(children, allowed_episodes, t);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (!children.empty()) check_children(children, allowed_episodes, t);
}

TEST(ReadersBesideAWriter, GenerateAddingAShard) {
  Scratch s("readers-generate");
  const std::string dir = s / "data";
  ASSERT_TRUE(run(generate_args(dir, 5, 61), s / "first").exited(0));
  const size_t first = dataset::ShardReader(dataset::list_shards(dir).at(0)).episodes().size();
  const int kEpisodes = 240;
  Child writer(generate_args(dir, kEpisodes, 62), s / "writer");
  ReadTally t;
  read_while_running(writer, dir, {first, first + kEpisodes}, s / "read", t);
  const Outcome w = writer.wait();
  ASSERT_TRUE(w.exited(0)) << w.describe();
  EXPECT_EQ(dataset::list_shards(dir).size(), 2u);
  EXPECT_GT(t.in_process, 10) << "the writer finished too fast to be read beside";
  report_figure("readers", "concurrent-read", "generate adding a shard", t.in_process + t.children, 0, t.bad,
                {{"in_process", t.in_process}, {"children", t.children}, {"shard_counts", t.shard_counts}});
}

TEST(ReadersBesideAWriter, DaggerAddingRoundShards) {
  Scratch s("readers-dagger");
  const std::string run_dir = s / "run";
  Child writer({"dagger", "--rounds", "3", "--episodes-per-round", "6", "--epochs", "1", "--seed", "3", "--threads",
                "1", "--eval-episodes", "0", "--width", "80", "--height", "48", "--out", run_dir, "--quiet"},
               s / "writer");
  // Episodes a reader may see: whole rounds only (6 each).
  ReadTally t;
  read_while_running(writer, run_dir + "/data", {0, 6, 12, 18}, s / "read", t);
  const Outcome w = writer.wait();
  ASSERT_TRUE(w.exited(0)) << w.describe();
  report_figure("readers", "concurrent-read", "dagger adding round shards", t.in_process + t.children, 0, t.bad,
                {{"in_process", t.in_process}, {"children", t.children}, {"shard_counts", t.shard_counts}});
}

TEST(ReadersBesideAWriter, TrainRewritingItsCheckpoint) {
  Scratch s("readers-train");
  const std::string data = s / "data", ckpt = s / "model.h5";
  ASSERT_TRUE(run(generate_args(data, 16, 63), s / "gen").exited(0));
  Child writer({"train", "--data", data, "--epochs", "4", "--batch", "16", "--threads", "1", "--out", ckpt, "--quiet"},
               s / "writer");
  int reads = 0, bad = 0, last_epoch = -1;
  while (!writer.finished()) {
    if (!fs::exists(ckpt)) continue;
    try {
      const train::Checkpoint c = train::load_checkpoint(ckpt);  // every tensor's checksum
      EXPECT_GE(c.epoch, last_epoch) << "an older checkpoint replaced a newer one";
      last_epoch = c.epoch;
    } catch (const std::exception& e) {
      ++bad;
      ADD_FAILURE() << "a reader saw a partial checkpoint: " << e.what();
    }
    ++reads;
  }
  const Outcome w = writer.wait();
  ASSERT_TRUE(w.exited(0)) << w.describe();
  EXPECT_EQ(train::load_checkpoint_header(ckpt).epoch, 4);
  EXPECT_GT(reads, 5);
  report_figure("readers", "concurrent-read", "train rewriting its checkpoint", reads, 0, bad,
                {{"epochs_seen_up_to", last_epoch}});
}

}  // namespace
}  // namespace raygate::reliability
