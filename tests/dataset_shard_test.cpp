// Shards: records in = records out, frames bit-exact, determinism, the writer's rules.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>

#include "dataset/merge.hpp"
#include "dataset/verify.hpp"
#include "tests/dataset_fixture.hpp"

namespace raygate::dataset {
namespace {

using testing::make_content;
using testing::ScratchDir;
using testing::write_shard;

void expect_same_episode(const EpisodeRecord& a, const EpisodeRecord& b) {
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.mode, b.mode);
  EXPECT_EQ(a.split, b.split);
  EXPECT_EQ(a.instruction_id, b.instruction_id);
  EXPECT_EQ(a.instruction, b.instruction);
  EXPECT_EQ(a.tokens, b.tokens);
  EXPECT_EQ(a.target_object, b.target_object);
  EXPECT_EQ(a.target_slot, b.target_slot);
  for (int k = 0; k < kObjectsPerEpisode; ++k) {
    EXPECT_EQ(a.objects[k].object_id, b.objects[k].object_id);
    EXPECT_EQ(a.objects[k].x, b.objects[k].x);
    EXPECT_EQ(a.objects[k].y, b.objects[k].y);
  }
  EXPECT_EQ(a.agent_x, b.agent_x);
  EXPECT_EQ(a.agent_y, b.agent_y);
  EXPECT_EQ(a.agent_heading, b.agent_heading);
  EXPECT_EQ(a.outcome, b.outcome);
  EXPECT_EQ(a.length, b.length);
  EXPECT_EQ(a.round, b.round);
  EXPECT_EQ(a.beta, b.beta);
}

TEST(Shard, RoundTripKeepsEveryRecordAndFrameBitExact) {
  ScratchDir dir;
  const auto c = make_content(9, 1);
  write_shard(dir / "a.h5", c, 2);
  const ShardReader r(dir / "a.h5");
  EXPECT_EQ(r.meta().config_json, c.meta.config_json);
  EXPECT_EQ(r.meta().tool_version, c.meta.tool_version);
  EXPECT_EQ(r.meta().height, c.meta.height);
  EXPECT_EQ(r.meta().width, c.meta.width);
  EXPECT_EQ(r.meta().vocabulary, c.meta.vocabulary);
  ASSERT_EQ(r.episodes().size(), c.episodes.size());
  ASSERT_EQ(r.num_steps(), c.num_steps());
  size_t row = 0;
  std::vector<uint8_t> frame(r.frame_bytes());
  for (size_t e = 0; e < c.episodes.size(); ++e) {
    expect_same_episode(r.episodes()[e], c.episodes[e]);
    EXPECT_EQ(r.episodes()[e].first_step, row);
    for (size_t k = 0; k < c.steps[e].size(); ++k, ++row) {
      const StepRecord& s = r.steps()[row];
      EXPECT_EQ(s.oracle_action, c.steps[e][k].oracle_action);
      EXPECT_EQ(s.action, c.steps[e][k].action);
      EXPECT_EQ(s.actor, c.steps[e][k].actor);
      EXPECT_EQ(s.episode, e);
      EXPECT_EQ(s.step, k);
      r.read_frame(row, frame.data());
      ASSERT_EQ(0, std::memcmp(frame.data(), c.frames[e].data() + k * r.frame_bytes(), r.frame_bytes()))
          << "frame " << row;
    }
  }
}

TEST(Shard, BatchedReadGivesTheFramesInTheAskedOrder) {
  ScratchDir dir;
  const auto c = make_content(4, 2);
  write_shard(dir / "a.h5", c);
  const ShardReader r(dir / "a.h5");
  const std::vector<size_t> indices{5, 0, 5, r.num_steps() - 1, 2};
  std::vector<uint8_t> batch(indices.size() * r.frame_bytes()), one(r.frame_bytes());
  r.read_frames(indices, batch.data(), 3);
  for (size_t k = 0; k < indices.size(); ++k) {
    r.read_frame(indices[k], one.data());
    EXPECT_EQ(0, std::memcmp(one.data(), batch.data() + k * r.frame_bytes(), r.frame_bytes()));
  }
  EXPECT_THROW(r.read_frame(r.num_steps(), one.data()), DatasetError);
  EXPECT_THROW(r.read_frames({0, r.num_steps() + 3}, batch.data(), 2), DatasetError);
}

TEST(Shard, SameRecordsGiveIdenticalFilesWhateverTheThreadCount) {
  ScratchDir dir;
  const auto c = make_content(6, 3);
  write_shard(dir / "a.h5", c, 1);
  write_shard(dir / "b.h5", c, 2);
  write_shard(dir / "c.h5", c, 4);
  const auto a = testing::file_bytes(dir / "a.h5");
  EXPECT_GT(a.size(), 1000u);
  EXPECT_EQ(a, testing::file_bytes(dir / "b.h5"));
  EXPECT_EQ(a, testing::file_bytes(dir / "c.h5"));
}

TEST(Shard, PrecompressedFramesGiveTheSameFile) {
  ScratchDir dir;
  const auto c = make_content(3, 4);
  write_shard(dir / "a.h5", c);
  {
    ShardWriter w(dir / "b.h5", c.meta);
    const size_t fb = size_t(c.meta.height) * c.meta.width * 3;
    for (size_t e = 0; e < c.episodes.size(); ++e) {
      std::vector<CompressedFrame> frames;
      for (size_t k = 0; k < c.steps[e].size(); ++k)
        frames.push_back(compress_frame(c.frames[e].data() + k * fb, c.meta.height, c.meta.width));
      w.add_episode(c.episodes[e], c.steps[e], std::move(frames));
    }
    w.commit();
  }
  EXPECT_EQ(testing::file_bytes(dir / "a.h5"), testing::file_bytes(dir / "b.h5"));
}

TEST(Shard, NoiseFramesAreStoredRawAndStillReadBack) {
  ScratchDir dir;
  auto c = make_content(2, 5);
  std::mt19937 rng(5);
  for (auto& f : c.frames)
    for (auto& b : f) b = uint8_t(rng());
  write_shard(dir / "a.h5", c);
  const ShardReader r(dir / "a.h5");
  EXPECT_TRUE(r.read_chunk(0).raw);
  std::vector<uint8_t> frame(r.frame_bytes());
  r.read_frame(1, frame.data());
  EXPECT_EQ(0, std::memcmp(frame.data(), c.frames[0].data() + r.frame_bytes(), r.frame_bytes()));
  EXPECT_TRUE(verify_shard(dir / "a.h5").ok);
}

TEST(Shard, ChunksAreCompressedWellBelowRaw) {
  ScratchDir dir;
  const auto c = make_content(8, 6, 168, 300);
  write_shard(dir / "a.h5", c, 2);
  const double raw = double(c.num_steps()) * 168 * 300 * 3;
  EXPECT_LT(double(std::filesystem::file_size(dir / "a.h5")), 0.3 * raw);
}

TEST(Shard, UncommittedWriterLeavesNothingBehind) {
  ScratchDir dir;
  const auto c = make_content(2, 7);
  {
    ShardWriter w(dir / "a.h5", c.meta);
    w.add_episode(c.episodes[0], c.steps[0], c.frames[0].data());
    EXPECT_TRUE(std::filesystem::exists(w.temp_path()));
    EXPECT_EQ(w.temp_path(), dir / "a.h5" + ".tmp-" + std::to_string(::getpid()));
    EXPECT_EQ(list_temporaries(dir.path()).size(), 1u);
    EXPECT_THROW(list_shards(dir.path()), DatasetError);  // the temporary is not a shard
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(Shard, ShardsAreNeverOverwritten) {
  ScratchDir dir;
  const auto c = make_content(2, 8);
  write_shard(dir / "a.h5", c);
  const auto before = testing::file_bytes(dir / "a.h5");
  EXPECT_THROW(ShardWriter(dir / "a.h5", c.meta), DatasetError);
  // Another writer that committed first wins; the later commit fails and cleans up.
  ShardWriter late(dir / "b.h5", c.meta);
  late.add_episode(c.episodes[0], c.steps[0], c.frames[0].data());
  write_shard(dir / "b.h5", c);
  const auto b = testing::file_bytes(dir / "b.h5");
  EXPECT_THROW(late.commit(), DatasetError);
  EXPECT_EQ(testing::file_bytes(dir / "b.h5"), b);
  EXPECT_EQ(testing::file_bytes(dir / "a.h5"), before);
}

TEST(Shard, BadRecordsAreRefusedWithTheirEpisodeNamed) {
  ScratchDir dir;
  const auto c = make_content(1, 9);
  auto expect_refused = [&](auto change, const std::string& words) {
    EpisodeRecord e = c.episodes[0];
    std::vector<StepRecord> steps = c.steps[0];
    change(e, steps);
    ShardWriter w(dir / "x.h5", c.meta);
    try {
      w.add_episode(e, steps, c.frames[0].data());
      ADD_FAILURE() << "accepted: " << words;
    } catch (const DatasetError& err) {
      EXPECT_NE(std::string(err.what()).find("episode 0"), std::string::npos) << err.what();
      EXPECT_NE(std::string(err.what()).find(words), std::string::npos) << err.what();
    }
  };
  expect_refused([](EpisodeRecord& e, auto&) { e.length += 1; }, "steps");
  expect_refused([](auto&, std::vector<StepRecord>& s) { s[0].action = 3; }, "action 3");
  expect_refused([](auto&, std::vector<StepRecord>& s) { s[0].actor = 2; }, "actor 2");
  expect_refused([](EpisodeRecord& e, auto&) { e.tokens.push_back(99); }, "vocabulary");
  expect_refused([](EpisodeRecord& e, auto&) { e.tokens.clear(); }, "no tokens");
  expect_refused([](EpisodeRecord& e, auto&) { e.target_slot = 7; }, "target slot");
  expect_refused([](EpisodeRecord& e, auto&) { e.beta = 1.5f; }, "beta");
  expect_refused([](EpisodeRecord& e, auto&) { e.mode = "caf\xc3\xa9"; }, "ASCII");
  EXPECT_THROW(ShardWriter(dir / "x.hdf5", c.meta), DatasetError);
  EXPECT_THROW(ShardWriter(dir / "missing/x.h5", c.meta), DatasetError);
  ShardWriter empty(dir / "e.h5", c.meta);
  EXPECT_THROW(empty.commit(), DatasetError);
}

TEST(Shard, MergeConcatenatesEpisodesAndFrames) {
  ScratchDir dir;
  const auto a = make_content(3, 11), b = make_content(2, 12);
  write_shard(dir / "a.h5", a);
  write_shard(dir / "b.h5", b);
  merge_shards({dir / "a.h5", dir / "b.h5"}, dir / "ab.h5", "test", 2);
  const ShardReader m(dir / "ab.h5"), ra(dir / "a.h5"), rb(dir / "b.h5");
  ASSERT_EQ(m.episodes().size(), 5u);
  ASSERT_EQ(m.num_steps(), ra.num_steps() + rb.num_steps());
  std::vector<uint8_t> x(m.frame_bytes()), y(m.frame_bytes());
  for (size_t i = 0; i < m.num_steps(); ++i) {
    const bool in_a = i < ra.num_steps();
    const ShardReader& src = in_a ? ra : rb;
    const size_t j = in_a ? i : i - ra.num_steps();
    EXPECT_EQ(m.steps()[i].action, src.steps()[j].action);
    EXPECT_EQ(m.steps()[i].episode, src.steps()[j].episode + (in_a ? 0 : 3));
    m.read_frame(i, x.data());
    src.read_frame(j, y.data());
    ASSERT_EQ(x, y) << i;
  }
  expect_same_episode(m.episodes()[3], rb.episodes()[0]);
  EXPECT_EQ(m.episodes()[3].first_step, ra.num_steps());
  EXPECT_NE(m.meta().config_json.find("merged_from"), std::string::npos);
  EXPECT_TRUE(verify_shard(dir / "ab.h5").ok);
  auto small = make_content(1, 13, 10, 20);
  write_shard(dir / "small.h5", small);
  EXPECT_THROW(merge_shards({dir / "a.h5", dir / "small.h5"}, dir / "bad.h5", "test"), DatasetError);
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.h5"));
}

TEST(Shard, ListShardsSkipsEverythingButCompleteShards) {
  ScratchDir dir;
  const auto c = make_content(1, 10);
  write_shard(dir / "b.h5", c);
  write_shard(dir / "a.h5", c);
  testing::put_file_bytes(dir / "c.h5.tmp-123", {1, 2, 3});
  testing::put_file_bytes(dir / "notes.txt", {1});
  std::filesystem::create_directory(dir / "sub.h5");
  EXPECT_EQ(list_shards(dir.path()), (std::vector<std::string>{dir / "a.h5", dir / "b.h5"}));
  EXPECT_EQ(list_temporaries(dir.path()), (std::vector<std::string>{dir / "c.h5.tmp-123"}));
  EXPECT_EQ(list_shards(dir / "b.h5"), (std::vector<std::string>{dir / "b.h5"}));
  EXPECT_THROW(list_shards(dir / "nothing"), DatasetError);
}

}  // namespace
}  // namespace raygate::dataset
