// Generation end to end: shards written by the library and by the binary, read back with
// dataset::ShardReader: counts consistent, every label the oracle's action recomputed from
// the stored episode, frames the renderer's, same seed -> identical arrays, the DAgger
// mixture recorded, no overwrite, and one-line errors for bad flags.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "dataset/shard.hpp"
#include "generator/renderer.hpp"
#include "generator/seeds.hpp"
#include "oracle/demonstrations.hpp"
#include "oracle/oracle.hpp"
#include "tests/scratch_test.hpp"

namespace raygate {
namespace {

namespace fs = std::filesystem;

GenerateOptions small(Mode mode, const std::string& out) {
  GenerateOptions o;
  o.config.width = 80;
  o.config.height = 45;
  o.mode = mode;
  o.split = Split::Train;
  o.episodes = 30;
  o.seed = 12;
  o.out_dir = out;
  o.threads = 2;
  return o;
}

std::vector<uint8_t> all_frames(const dataset::ShardReader& r) {
  const size_t bytes = static_cast<size_t>(r.meta().height) * r.meta().width * 3;
  std::vector<uint8_t> frames(r.num_steps() * bytes);
  for (size_t i = 0; i < r.num_steps(); ++i) r.read_frame(i, frames.data() + i * bytes);
  return frames;
}

// Replays every stored episode from its stored layout and actions: the labels must be the
// oracle's action in that state, the frames the renderer's view, the ending the stored one.
void check_shard_against_world(const std::string& path, const GenerateOptions& o, OracleVariant variant) {
  const dataset::ShardReader r(path);
  const auto& episodes = r.episodes();
  const auto& steps = r.steps();
  ASSERT_EQ(episodes.size(), o.episodes);
  const EnvConfig config = EnvConfig::from_json(nlohmann::json::parse(r.meta().config_json).at("env"));
  EXPECT_EQ(config.width, o.config.width);
  EXPECT_EQ(config.turn_degrees, o.config.turn_degrees);
  const Oracle oracle(config, variant);
  const Renderer renderer(config);
  std::vector<uint8_t> expected(renderer.frame_bytes()), stored(renderer.frame_bytes());
  size_t row = 0;
  for (size_t i = 0; i < episodes.size(); ++i) {
    const dataset::EpisodeRecord& rec = episodes[i];
    // The episode is the one its seed makes, from the train stream of the run seed.
    ASSERT_EQ(rec.seed, episode_seed(SeedStream::Train, o.seed, i));
    const Episode e = make_episode(config, o.mode, o.split, rec.seed);
    EXPECT_EQ(rec.mode, to_string(o.mode));
    EXPECT_EQ(rec.split, to_string(o.split));
    EXPECT_EQ(rec.instruction_id, e.instruction_id);
    EXPECT_EQ(rec.instruction, Catalog::standard().instruction(e.instruction_id).text);
    EXPECT_EQ(rec.tokens.size(), Catalog::standard().instruction(e.instruction_id).tokens.size());
    EXPECT_EQ(rec.target_slot, e.target_slot);
    EXPECT_EQ(rec.target_object, e.target().object_id);
    for (int s = 0; s < kObjectsPerEpisode; ++s) {
      EXPECT_EQ(rec.objects[s].object_id, e.objects[s].object_id);
      EXPECT_FLOAT_EQ(rec.objects[s].x, static_cast<float>(e.objects[s].x));
      EXPECT_FLOAT_EQ(rec.objects[s].y, static_cast<float>(e.objects[s].y));
    }
    EXPECT_FLOAT_EQ(rec.agent_x, static_cast<float>(e.start.x));
    EXPECT_FLOAT_EQ(rec.agent_heading, static_cast<float>(e.start.heading));
    EXPECT_EQ(rec.round, 0);
    EXPECT_EQ(rec.beta, 1.0f);
    AgentState state = initial_state(e);
    for (int k = 0; k < rec.length; ++k, ++row) {
      ASSERT_LT(row, steps.size());
      const dataset::StepRecord& st = steps[row];
      ASSERT_EQ(st.episode, i);
      ASSERT_EQ(st.step, k);
      ASSERT_FALSE(state.done());
      EXPECT_EQ(st.oracle_action, static_cast<uint8_t>(oracle.action(e, state))) << "episode " << i << " step " << k;
      EXPECT_EQ(st.action, st.oracle_action);
      EXPECT_EQ(st.actor, static_cast<uint8_t>(dataset::Actor::Oracle));
      renderer.render(e, state.pose, expected.data());
      r.read_frame(row, stored.data());
      ASSERT_EQ(stored, expected) << "frame of episode " << i << " step " << k;
      step(config, e, state, static_cast<Action>(st.action));
    }
    EXPECT_TRUE(state.done());
    EXPECT_EQ(rec.outcome, to_string(state.outcome));
  }
  EXPECT_EQ(row, steps.size());
  EXPECT_EQ(r.num_steps(), steps.size());
}

TEST(Generate, ShardHoldsTheOracleDemonstrationsOfTheWorld) {
  ScratchDir dir("generate");
  for (Mode mode : {Mode::Easy, Mode::Hard}) {
    const GenerateOptions o = small(mode, dir.path());
    const GenerateSummary s = generate_shard(o);
    EXPECT_TRUE(fs::exists(s.shard));
    EXPECT_EQ(fs::path(s.shard).parent_path(), fs::path(dir.path()));
    EXPECT_EQ(s.episodes, o.episodes);
    EXPECT_EQ(s.successes, o.episodes) << "the oracle finishes these";
    EXPECT_EQ(s.bytes_on_disk, fs::file_size(s.shard));
    check_shard_against_world(s.shard, o, OracleVariant::Direct);
    const auto meta = nlohmann::json::parse(dataset::ShardReader(s.shard).meta().config_json);
    EXPECT_EQ(meta.at("generation").at("seed"), o.seed);
    EXPECT_EQ(meta.at("generation").at("oracle"), "oracle-direct");
    EXPECT_EQ(meta.at("generation").at("seed_stream"), "train");
  }
}

TEST(Generate, ScanVariantLabelsWithScan) {
  ScratchDir dir("generate");
  GenerateOptions o = small(Mode::Hard, dir.path());
  o.oracle = "scan";
  o.episodes = 15;
  const GenerateSummary s = generate_shard(o);
  check_shard_against_world(s.shard, o, OracleVariant::Scan);
}

TEST(Generate, SameSeedAndConfigGiveIdenticalArraysForAnyThreadCount) {
  ScratchDir a("generate"), b("generate"), c("generate");
  GenerateOptions o = small(Mode::Medium, a.path());
  const std::string first = generate_shard(o).shard;
  o.out_dir = b.path();
  o.threads = 1;
  o.batch_size = 3;
  const std::string second = generate_shard(o).shard;
  EXPECT_EQ(fs::path(first).filename(), fs::path(second).filename()) << "the name is deterministic";
  const dataset::ShardReader ra(first), rb(second);
  ASSERT_EQ(ra.num_steps(), rb.num_steps());
  for (size_t i = 0; i < ra.num_steps(); ++i) {
    EXPECT_EQ(ra.steps()[i].oracle_action, rb.steps()[i].oracle_action);
    EXPECT_EQ(ra.steps()[i].action, rb.steps()[i].action);
    EXPECT_EQ(ra.steps()[i].episode, rb.steps()[i].episode);
    EXPECT_EQ(ra.steps()[i].step, rb.steps()[i].step);
  }
  for (size_t i = 0; i < ra.episodes().size(); ++i) {
    EXPECT_EQ(ra.episodes()[i].seed, rb.episodes()[i].seed);
    EXPECT_EQ(ra.episodes()[i].outcome, rb.episodes()[i].outcome);
  }
  EXPECT_EQ(ra.meta().config_json, rb.meta().config_json);
  EXPECT_TRUE(all_frames(ra) == all_frames(rb));
  // Another seed is another shard with other maps.
  o.out_dir = c.path();
  o.seed = 13;
  const dataset::ShardReader rc(generate_shard(o).shard);
  EXPECT_NE(rc.episodes()[0].seed, ra.episodes()[0].seed);
  EXPECT_NE(fs::path(rc.path()).filename(), fs::path(first).filename());
}

TEST(Generate, RefusesToOverwriteAShard) {
  ScratchDir dir("generate");
  const GenerateOptions o = small(Mode::Easy, dir.path());
  const GenerateSummary s = generate_shard(o);
  const auto before = fs::file_size(s.shard);
  try {
    generate_shard(o);
    FAIL() << "a second run with the same seed and config must not overwrite";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("already exists"), std::string::npos) << e.what();
  }
  EXPECT_EQ(fs::file_size(s.shard), before);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator{}), 1);
}

// Turns right always: a learner stand-in for the DAgger mixture.
class AlwaysRight final : public Policy {
 public:
  void act(const std::vector<Observation>& batch, std::vector<Action>& actions) override {
    actions.assign(batch.size(), Action::TurnRight);
  }
  bool needs_frames() const override { return false; }
  std::string name() const override { return "always-right"; }
};

TEST(Generate, MixtureRecordsWhoActedWithOracleLabels) {
  ScratchDir dir("generate");
  GenerateOptions o = small(Mode::Hard, dir.path());
  o.episodes = 20;
  AlwaysRight learner;
  const GenerateSummary s = generate_shard(o, &learner, 0.5, 3);
  EXPECT_NE(fs::path(s.shard).filename().string().find("-r3-"), std::string::npos);
  const dataset::ShardReader r(s.shard);
  const Oracle oracle(o.config);
  int learner_steps = 0;
  size_t row = 0;
  for (const auto& rec : r.episodes()) {
    EXPECT_EQ(rec.round, 3);
    EXPECT_FLOAT_EQ(rec.beta, 0.5f);
    const Episode e = make_episode(o.config, o.mode, o.split, rec.seed);
    AgentState state = initial_state(e);
    for (int k = 0; k < rec.length; ++k, ++row) {
      const auto& st = r.steps()[row];
      EXPECT_EQ(st.oracle_action, static_cast<uint8_t>(oracle.action(e, state)));
      if (st.actor == static_cast<uint8_t>(dataset::Actor::Learner)) {
        EXPECT_EQ(st.action, static_cast<uint8_t>(Action::TurnRight));
        ++learner_steps;
      } else {
        EXPECT_EQ(st.action, st.oracle_action);
      }
      step(o.config, e, state, static_cast<Action>(st.action));
    }
  }
  EXPECT_GT(learner_steps, 20);
  const auto meta = nlohmann::json::parse(r.meta().config_json);
  EXPECT_EQ(meta.at("generation").at("learner"), "always-right");
  EXPECT_EQ(meta.at("generation").at("round"), 3);
}

struct CommandRun {
  int status;
  std::string out, err;
};

CommandRun run_binary(const std::string& args) {
  ScratchDir io("generate");
  const std::string out = io.path() + "/out", err = io.path() + "/err";
  const std::string cmd = std::string(RAYGATE_BINARY) + " " + args + " >" + out + " 2>" + err;
  const int raw = std::system(cmd.c_str());
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  };
  return {WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, slurp(out), slurp(err)};
}

TEST(GenerateCommand, WritesAShardAtTheDefaultFrameSize) {
  ScratchDir dir("generate");
  const std::string out = dir.path() + "/new/folder";
  const CommandRun r = run_binary("generate --mode hard --split test --episodes 6 --seed 5 --out " + out + " --threads 2");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("wrote "), std::string::npos) << r.out;
  const auto shards = dataset::list_shards(out);
  ASSERT_EQ(shards.size(), 1u);
  EXPECT_EQ(fs::path(shards[0]).filename().string().rfind("shard-hard-test-s5-r0-", 0), 0u) << shards[0];
  const dataset::ShardReader reader(shards[0]);
  EXPECT_EQ(reader.meta().width, 300);
  EXPECT_EQ(reader.meta().height, 168);
  EXPECT_EQ(reader.meta().tool_version, RAYGATE_VERSION);
  EXPECT_EQ(reader.meta().vocabulary, Catalog::standard().vocabulary());
  EXPECT_EQ(reader.episodes().size(), 6u);
  for (const auto& e : reader.episodes()) {
    EXPECT_EQ(e.split, "test");
    EXPECT_EQ(Catalog::standard().instruction(e.instruction_id).split, Split::Test);
  }
  // Run again: the same shard exists, so it refuses with one line.
  const CommandRun again = run_binary("generate --mode hard --split test --episodes 6 --seed 5 --out " + out);
  EXPECT_NE(again.status, 0);
  EXPECT_NE(again.err.find("already exists"), std::string::npos) << again.err;
}

TEST(GenerateCommand, BadFlagsGiveOneLineErrors) {
  ScratchDir dir("generate");
  for (const std::string flags :
       {"--mode sideways --episodes 5", "--mode easy --split validation --episodes 5", "--mode easy --episodes 0",
        "--mode easy --episodes -4", "--mode easy --episodes 5 --oracle psychic", "--mode easy --episodes 5 --seed -1",
        "--mode easy --episodes 5 --threads -2", "--mode easy --episodes 5 --config /nonexistent/cfg.json"}) {
    const CommandRun r = run_binary("generate " + flags + " --out " + dir.path() + " --quiet");
    EXPECT_NE(r.status, 0) << flags;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << flags << ": " << r.err;
    EXPECT_EQ(r.err.rfind("raygate: error: ", 0), 0u) << flags << ": " << r.err;
  }
  EXPECT_TRUE(fs::is_empty(dir.path())) << "nothing written on bad flags";
}

}  // namespace
}  // namespace raygate
