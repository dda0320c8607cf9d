// Evaluation: the Wilson interval, evaluation seeds from the MT/ZSL streams only (never a
// training seed), the report's counts and JSON, and `raygate eval` with its errors.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "eval/accuracy.hpp"
#include "oracle/oracle.hpp"
#include "tests/scratch_test.hpp"

namespace raygate {
namespace {

TEST(Wilson, MatchesKnownValuesAndEnds) {
  const Interval a = wilson_interval(81, 100);  // p = 0.81, n = 100
  EXPECT_NEAR(a.low, 0.7222, 5e-4);
  EXPECT_NEAR(a.high, 0.8749, 5e-4);
  const Interval none = wilson_interval(0, 10);
  EXPECT_EQ(none.low, 0);
  EXPECT_NEAR(none.high, 0.2775, 5e-4);
  const Interval all = wilson_interval(10, 10);
  EXPECT_EQ(all.high, 1);
  EXPECT_NEAR(all.low, 0.7225, 5e-4);
  const Interval big = wilson_interval(500, 1000);
  EXPECT_NEAR(big.low, 0.4691, 5e-4);
  EXPECT_NEAR(big.high, 0.5309, 5e-4);
  EXPECT_THROW(wilson_interval(3, 2), std::invalid_argument);
}

// Remembers the seed of every episode evaluated.
class SeedSink final : public RolloutSink {
 public:
  void consume(EpisodeTrace&& t) override { seeds.push_back(t.episode.seed); }
  std::vector<uint64_t> seeds;
};

TEST(Eval, NeverUsesATrainingSeed) {
  Oracle oracle(EnvConfig{});
  std::set<uint64_t> train_seeds;
  for (uint64_t run : {0, 1, 7})
    for (uint64_t i = 0; i < 200; ++i) train_seeds.insert(episode_seed(SeedStream::Train, run, i));
  for (Split split : {Split::Train, Split::Test}) {
    for (uint64_t run : {0, 1, 7}) {
      EvalOptions o;
      o.mode = Mode::Easy;
      o.split = split;
      o.episodes = 200;
      o.seed = run;
      SeedSink sink;
      const AccuracyReport r = evaluate_accuracy(o, oracle, &sink);
      ASSERT_EQ(sink.seeds.size(), 200u);
      EXPECT_EQ(r.episodes, 200u);
      for (uint64_t seed : sink.seeds) {
        EXPECT_EQ(episode_seed_parts(seed).stream, split == Split::Train ? SeedStream::MtEval : SeedStream::ZslEval);
        EXPECT_EQ(train_seeds.count(seed), 0u);
      }
      // Episodes of the test split use the 15 zero-shot instructions only.
      const auto source = eval_episodes(o);
      for (size_t i = 0; i < 50; ++i)
        EXPECT_EQ(Catalog::standard().instruction(source(i).instruction_id).split, split);
    }
  }
  EXPECT_EQ(eval_stream(Split::Train), SeedStream::MtEval);
  EXPECT_EQ(eval_stream(Split::Test), SeedStream::ZslEval);
}

TEST(Eval, ReportCountsEndingsAndLengths) {
  const std::vector<EpisodeResult> results = {{Outcome::Success, 4, 0},     {Outcome::Success, 6, 1},
                                              {Outcome::WrongObject, 3, 2}, {Outcome::Timeout, 30, -1},
                                              {Outcome::Success, 7, 3}};
  const AccuracyReport r = summarize(results, "p", Mode::Medium, Split::Test);
  EXPECT_EQ(r.episodes, 5u);
  EXPECT_EQ(r.successes, 3u);
  EXPECT_DOUBLE_EQ(r.accuracy, 0.6);
  EXPECT_DOUBLE_EQ(r.wrong_object_rate, 0.2);
  EXPECT_DOUBLE_EQ(r.timeout_rate, 0.2);
  EXPECT_DOUBLE_EQ(r.mean_length, 10);
  EXPECT_DOUBLE_EQ(r.ci_low, wilson_interval(3, 5).low);
  const auto j = r.to_json();
  for (const char* key : {"accuracy", "ci_low", "ci_high", "episodes", "mean_length", "wrong_object_rate",
                          "timeout_rate", "looped_timeout_rate", "mode", "split", "policy"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j.at("mode"), "medium");
  EXPECT_EQ(j.at("split"), "test");
}

TEST(Eval, ScoresByTheTargetsType) {
  const Catalog& catalog = Catalog::standard();
  const int keycard = catalog.find_instruction("keycard").id, pillar = catalog.find_instruction("red pillar").id;
  // Episodes 0 and 1 ask for a keycard, 2 for a pillar.
  const EpisodeSource source = [&](size_t i) {
    return make_episode(EnvConfig{}, Mode::Easy, Split::Train, 100 + i, i < 2 ? keycard : pillar);
  };
  const std::vector<EpisodeResult> results = {
      {Outcome::Success, 4, 0}, {Outcome::WrongObject, 3, 1}, {Outcome::Timeout, 30, -1}};
  const std::vector<TypeScore> s = score_by_target_type(results, source);
  ASSERT_EQ(s.size(), 5u);
  EXPECT_EQ(s[0].type, "torch");
  EXPECT_EQ(s[2].type, "keycard");
  EXPECT_EQ(s[2].episodes, 2u);
  EXPECT_EQ(s[2].successes, 1u);
  EXPECT_EQ(s[1].type, "pillar");
  EXPECT_EQ(s[1].episodes, 1u);
  EXPECT_EQ(s[1].successes, 0u);
  EXPECT_EQ(s[0].episodes + s[3].episodes + s[4].episodes, 0u);

  // Through evaluate_accuracy: the counts add up, every type is asked for, the oracle never fails.
  Oracle oracle(EnvConfig{});
  EvalOptions o;
  o.episodes = 300;
  const AccuracyReport r = evaluate_accuracy(o, oracle);
  ASSERT_EQ(r.by_target_type.size(), 5u);
  uint64_t episodes = 0;
  for (const TypeScore& t : r.by_target_type) {
    EXPECT_GT(t.episodes, 10u) << t.type;
    EXPECT_EQ(t.successes, t.episodes) << t.type;
    episodes += t.episodes;
  }
  EXPECT_EQ(episodes, 300u);
  EXPECT_EQ(r.to_json().at("by_target_type").at("skullkey").at("accuracy"), 1.0);
  EXPECT_NE(r.to_text().find("accuracy by target type: torch "), std::string::npos);
}

TEST(Eval, ScoresByInstruction) {
  const Catalog& catalog = Catalog::standard();
  const int keycard = catalog.find_instruction("keycard").id, pillar = catalog.find_instruction("red pillar").id;
  const EpisodeSource source = [&](size_t i) {
    return make_episode(EnvConfig{}, Mode::Easy, Split::Train, 100 + i, i < 3 ? keycard : pillar);
  };
  const std::vector<EpisodeResult> results = {
      {Outcome::Success, 4, 0}, {Outcome::WrongObject, 3, 1}, {Outcome::Success, 5, 2}, {Outcome::Timeout, 30, -1}};
  const std::vector<InstructionScore> s = score_by_instruction(results, source);
  ASSERT_EQ(s.size(), 2u);  // only the instructions evaluated, in id order
  EXPECT_EQ(s[0].instruction_id, std::min(keycard, pillar));
  const InstructionScore& k = s[0].instruction_id == keycard ? s[0] : s[1];
  const InstructionScore& p = s[0].instruction_id == keycard ? s[1] : s[0];
  EXPECT_EQ(k.text, "Go to the keycard");
  EXPECT_EQ(k.episodes, 3u);
  EXPECT_EQ(k.successes, 2u);
  EXPECT_EQ(p.episodes, 1u);
  EXPECT_EQ(p.successes, 0u);

  AccuracyReport r = summarize(results, "test", Mode::Easy, Split::Train);
  r.by_instruction = s;
  EXPECT_EQ(r.to_json().at("by_instruction").at("Go to the keycard").at("successes"), 2);
  EXPECT_NE(r.to_text().find("hardest instructions: \"Go to the red pillar\" 0/1, \"Go to the keycard\" 2/3"),
            std::string::npos)
      << r.to_text();

  // Through evaluate_accuracy: every training instruction's episodes add up to the total.
  Oracle oracle(EnvConfig{});
  EvalOptions o;
  o.episodes = 200;
  const AccuracyReport e = evaluate_accuracy(o, oracle);
  uint64_t episodes = 0;
  for (const InstructionScore& i : e.by_instruction) {
    EXPECT_EQ(catalog.instruction(i.instruction_id).split, Split::Train) << i.text;
    episodes += i.episodes;
  }
  EXPECT_EQ(episodes, 200u);
  EXPECT_GT(e.by_instruction.size(), 40u);
  EXPECT_EQ(e.to_text().find("hardest instructions"), std::string::npos) << "the oracle fails none";
}

TEST(Eval, SameResultForAnyThreadCount) {
  Oracle oracle(EnvConfig{}, OracleVariant::Scan);
  EvalOptions o;
  o.mode = Mode::Hard;
  o.episodes = 200;
  o.threads = 1;
  const AccuracyReport one = evaluate_accuracy(o, oracle);
  o.threads = 2;
  o.batch_size = 5;
  const AccuracyReport two = evaluate_accuracy(o, oracle);
  EXPECT_EQ(one.successes, two.successes);
  EXPECT_EQ(one.mean_length, two.mean_length);
}

struct CommandRun {
  int status;
  std::string out, err;
};

CommandRun run_binary(const std::string& args) {
  const ScratchDir dir("eval");
  const std::string out = dir / "out", err = dir / "err";
  const int raw = std::system((std::string(RAYGATE_BINARY) + " " + args + " >" + out + " 2>" + err).c_str());
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  };
  return CommandRun{WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, slurp(out), slurp(err)};
}

TEST(EvalCommand, PrintsOneJsonObject) {
  const CommandRun r = run_binary("eval --policy oracle --mode medium --split test --episodes 100 --seed 3 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("episodes"), 100);
  EXPECT_GE(j.at("accuracy").get<double>(), 0.99);
  EXPECT_LE(j.at("ci_low").get<double>(), j.at("accuracy").get<double>());
  EXPECT_EQ(j.at("split"), "test");
  EXPECT_EQ(j.at("policy"), "oracle-direct");
  // Per episode, in order: as many as evaluated, adding up to the summary.
  const auto& outcomes = j.at("outcomes");
  const auto& lengths = j.at("lengths");
  ASSERT_EQ(outcomes.size(), 100u);
  ASSERT_EQ(lengths.size(), 100u);
  int successes = 0;
  double length = 0;
  for (size_t i = 0; i < 100; ++i) {
    successes += outcomes[i] == "success";
    length += lengths[i].get<int>();
  }
  EXPECT_EQ(successes, j.at("successes").get<int>());
  EXPECT_DOUBLE_EQ(length / 100, j.at("mean_length").get<double>());
  const CommandRun text = run_binary("eval --policy oracle --oracle scan --mode easy --episodes 20");
  ASSERT_EQ(text.status, 0) << text.err;
  EXPECT_NE(text.out.find("Wilson"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("oracle-scan"), std::string::npos) << text.out;
}

TEST(EvalCommand, BadFlagsGiveOneLineErrors) {
  for (const std::string flags :
       {"--mode hardest", "--mode easy --split holdout", "--mode easy --episodes 0", "--mode easy --episodes -10",
        "--mode easy --policy random", "--mode easy --oracle psychic", "--mode easy --seed 99999999999"}) {
    const CommandRun r = run_binary("eval " + flags);
    EXPECT_NE(r.status, 0) << flags;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << flags << ": " << r.err;
    EXPECT_EQ(r.err.rfind("raygate: error: ", 0), 0u) << flags << ": " << r.err;
  }
}

}  // namespace
}  // namespace raygate
