// A shard reads with plain h5py (no plugins): scripts/read_shard.py prints what it sees
// and it must match the C++ reader, frames included; its checksum re-check must pass.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "tests/dataset_fixture.hpp"
#include "tests/requirement.hpp"

namespace raygate::dataset {
namespace {

std::string run(const std::string& command, int* status) {
  std::string out;
  FILE* p = ::popen(command.c_str(), "r");
  if (!p) return out;
  char buf[65536];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  *status = ::pclose(p);
  return out;
}

TEST(H5py, ReadsEverythingTheCppReaderReads) {
  RAYGATE_REQUIRE(python_can_import("h5py, numpy"), "/usr/bin/python3 has no h5py (Debian's python3-h5py)");
  testing::ScratchDir dir;
  const auto c = testing::make_content(5, 21);
  testing::write_shard(dir / "a.h5", c, 2);
  int status = -1;
  const std::string out =
      run("/usr/bin/python3 " RAYGATE_SOURCE_DIR "/scripts/read_shard.py " + (dir / "a.h5") + " 2>&1", &status);
  ASSERT_EQ(status, 0) << out;
  const auto j = nlohmann::json::parse(out);
  const ShardReader r(dir / "a.h5");

  EXPECT_EQ(j["format"], "raygate-shard");
  EXPECT_EQ(j["schema_version"], kSchemaVersion);
  EXPECT_EQ(j["config"], nlohmann::json::parse(c.meta.config_json));
  EXPECT_EQ(j["tool_version"], c.meta.tool_version);
  EXPECT_EQ(j["height"], c.meta.height);
  EXPECT_EQ(j["width"], c.meta.width);
  EXPECT_EQ(j["num_steps"], r.num_steps());
  EXPECT_EQ(j["num_episodes"], r.episodes().size());
  EXPECT_EQ(j["vocabulary"].get<std::vector<std::string>>(), c.meta.vocabulary);
  EXPECT_EQ(j["bad_checksums"], nlohmann::json::array());
  EXPECT_EQ(j["frame_shape"], (std::vector<size_t>{r.num_steps(), size_t(c.meta.height), size_t(c.meta.width), 3}));

  for (size_t i = 0; i < r.num_steps(); ++i) {
    const StepRecord& s = r.steps()[i];
    EXPECT_EQ(j["oracle_action"][i], s.oracle_action);
    EXPECT_EQ(j["action"][i], s.action);
    EXPECT_EQ(j["actor"][i], s.actor);
    EXPECT_EQ(j["episode"][i], s.episode);
    EXPECT_EQ(j["step"][i], s.step);
  }
  const auto& ep = j["episodes"];
  for (size_t e = 0; e < r.episodes().size(); ++e) {
    const EpisodeRecord& x = r.episodes()[e];
    EXPECT_EQ(ep["seed"][e], x.seed);
    EXPECT_EQ(ep["mode"][e], x.mode);
    EXPECT_EQ(ep["split"][e], x.split);
    EXPECT_EQ(ep["instruction_id"][e], x.instruction_id);
    EXPECT_EQ(ep["instruction"][e], x.instruction);
    EXPECT_EQ(ep["tokens"][e].get<std::vector<int32_t>>(), x.tokens);
    EXPECT_EQ(ep["target_object"][e], x.target_object);
    EXPECT_EQ(ep["target_slot"][e], x.target_slot);
    for (int k = 0; k < kObjectsPerEpisode; ++k) {
      EXPECT_EQ(ep["object_id"][e][k], x.objects[k].object_id);
      EXPECT_EQ(ep["object_xy"][e][k][0].get<float>(), x.objects[k].x);
      EXPECT_EQ(ep["object_xy"][e][k][1].get<float>(), x.objects[k].y);
    }
    EXPECT_EQ(ep["agent_start"][e][0].get<float>(), x.agent_x);
    EXPECT_EQ(ep["agent_start"][e][1].get<float>(), x.agent_y);
    EXPECT_EQ(ep["agent_start"][e][2].get<float>(), x.agent_heading);
    EXPECT_EQ(ep["outcome"][e], x.outcome);
    EXPECT_EQ(ep["length"][e], x.length);
    EXPECT_EQ(ep["round"][e], x.round);
    EXPECT_EQ(ep["beta"][e].get<float>(), x.beta);
    EXPECT_EQ(ep["first_step"][e], x.first_step);
  }
  std::vector<uint8_t> frame(r.frame_bytes());
  for (size_t i = 0; i < r.num_steps(); ++i) {
    r.read_frame(i, frame.data());
    EXPECT_EQ(j["frame_crc32"][i], crc32(frame.data(), frame.size())) << "frame " << i;
  }
}

}  // namespace
}  // namespace raygate::dataset
