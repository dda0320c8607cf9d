// The BC/DAgger loop at a tiny image size: the beta schedule, one shard per round with its
// round and beta, who acted consistent with beta, growing training data, the MT curve,
// round 1 copied from a BC run of the same options and GEMM kernel, and resume after a kill -9
// (the same final weights as an uninterrupted run).
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "tests/scratch_test.hpp"
#include "dataset/shard.hpp"
#include "generator/mixture_policy.hpp"
#include "generator/seeds.hpp"
#include "train/checkpoint.hpp"
#include "train/dagger.hpp"
#include "train/model_state.hpp"
#include "train/nn/gemm.hpp"
#include "train/trainer.hpp"
#include "tests/earlier_settings.hpp"

namespace raygate::train {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class DaggerTest : public ScratchTest {
 protected:
  DaggerTest() : ScratchTest("dagger") {}

  // Small enough to run in seconds: 48x64 frames (the convs' near-minimum), few episodes.
  DaggerOptions tiny(ImitationAlgo algo, const std::string& out) const {
    DaggerOptions o;
    o.train = test::earlier_dagger_settings();
    o.episodes_per_round = 100;
    o.algo = algo;
    o.model = ModelKind::gated_attention;
    o.mode = Mode::Easy;
    o.rounds = 3;
    o.episodes_per_round = 12;
    o.train.epochs = 1;
    o.seed = 5;
    o.env.width = 64;
    o.env.height = 48;
    o.train.batch = 16;
    o.threads = 2;
    o.out_dir = out;
    o.progress = false;
    return o;
  }
};

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

// Every tensor of two checkpoints, bit for bit.
void expect_same_weights(const std::string& a, const std::string& b) {
  const Checkpoint x = load_checkpoint(a), y = load_checkpoint(b);
  ASSERT_EQ(x.parameters.size(), y.parameters.size());
  for (size_t i = 0; i < x.parameters.size(); ++i) {
    EXPECT_EQ(x.parameters[i].name, y.parameters[i].name);
    EXPECT_TRUE(x.parameters[i].values == y.parameters[i].values) << x.parameters[i].name << " differs";
  }
}

TEST(DaggerScheduleTest, BetaFallsLinearlyFromOneToZero) {
  EXPECT_DOUBLE_EQ(round_beta(ImitationAlgo::dagger, 1, 4), 1.0);
  EXPECT_DOUBLE_EQ(round_beta(ImitationAlgo::dagger, 2, 4), 2.0 / 3);
  EXPECT_DOUBLE_EQ(round_beta(ImitationAlgo::dagger, 3, 4), 1.0 / 3);
  EXPECT_DOUBLE_EQ(round_beta(ImitationAlgo::dagger, 4, 4), 0.0);
  EXPECT_DOUBLE_EQ(round_beta(ImitationAlgo::dagger, 1, 1), 1.0);
  for (int r = 1; r <= 4; ++r) EXPECT_DOUBLE_EQ(round_beta(ImitationAlgo::bc, r, 4), 1.0);
  EXPECT_THROW(round_beta(ImitationAlgo::dagger, 0, 4), std::invalid_argument);
  EXPECT_THROW(round_beta(ImitationAlgo::dagger, 5, 4), std::invalid_argument);
  std::set<uint64_t> seeds;
  for (int r = 1; r <= 1000; ++r) {
    uint64_t s = round_run_seed(7, r);
    EXPECT_LT(s, uint64_t{1} << 32);
    seeds.insert(s);
  }
  EXPECT_EQ(seeds.size(), 1000u);
  EXPECT_EQ(parse_imitation_algo("bc"), ImitationAlgo::bc);
  EXPECT_THROW(parse_imitation_algo("a3c"), std::invalid_argument);
}

TEST_F(DaggerTest, DaggerRoundsRecordBetaAndWhoActed) {
  DaggerOptions o = tiny(ImitationAlgo::dagger, path("run"));
  std::vector<std::pair<std::string, int>> evaluated;
  const DaggerResult r = run_dagger(o, [&](const std::string& ckpt, int round) {
    evaluated.emplace_back(ckpt, round);
    return json{{"accuracy", 0.1 * round}, {"ci_low", 0.0}, {"ci_high", 1.0}, {"episodes", 4}};
  });
  ASSERT_EQ(r.rounds.size(), 3u);
  ASSERT_EQ(evaluated.size(), 3u);
  const double betas[] = {1.0, 0.5, 0.0};
  std::set<uint64_t> all_seeds;
  for (int i = 0; i < 3; ++i) {
    const RoundRecord& rec = r.rounds[i];
    const int round = i + 1;
    EXPECT_EQ(rec.round, round);
    EXPECT_DOUBLE_EQ(rec.beta, betas[i]);
    EXPECT_EQ(evaluated[i].first, path("run/round-" + std::to_string(round) + ".h5"));
    EXPECT_TRUE(fs::exists(rec.checkpoint));
    // The shard: in RUN_DIR/data, every episode with the round and beta, train maps of this round's seed.
    ASSERT_EQ(rec.shards.size(), 1u);
    EXPECT_EQ(fs::path(rec.shards[0]).parent_path(), fs::path(path("run/data")));
    dataset::ShardReader shard(rec.shards[0]);
    ASSERT_EQ(shard.episodes().size(), 12u);
    for (size_t e = 0; e < shard.episodes().size(); ++e) {
      const auto& ep = shard.episodes()[e];
      EXPECT_EQ(ep.round, round);
      EXPECT_FLOAT_EQ(ep.beta, static_cast<float>(betas[i]));
      EXPECT_EQ(ep.seed, episode_seed(SeedStream::Train, rec.run_seed, e));
      EXPECT_TRUE(all_seeds.insert(ep.seed).second) << "a map seen in two rounds";
    }
    // Who acted: exactly the mixture's coin for (episode seed, step) against beta.
    uint64_t oracle = 0, learner = 0;
    for (const auto& s : shard.steps()) {
      const bool oracle_acts = mixture_coin(shard.episodes()[s.episode].seed, s.step) < betas[i];
      EXPECT_EQ(s.actor, static_cast<uint8_t>(oracle_acts ? dataset::Actor::Oracle : dataset::Actor::Learner));
      (s.actor == static_cast<uint8_t>(dataset::Actor::Oracle) ? oracle : learner) += 1;
      if (s.actor == static_cast<uint8_t>(dataset::Actor::Oracle)) {
        EXPECT_EQ(s.action, s.oracle_action);
      }
    }
    EXPECT_EQ(oracle, rec.oracle_steps);
    EXPECT_EQ(learner, rec.learner_steps);
    EXPECT_EQ(oracle + learner, shard.num_steps());
    if (round == 1) {
      EXPECT_EQ(learner, 0u);
    }
    if (round == 3) {
      EXPECT_EQ(oracle, 0u);
    }
    if (round == 2) {  // beta 0.5: a share within 4 standard deviations
      const double n = static_cast<double>(oracle + learner);
      EXPECT_NEAR(oracle / n, 0.5, 4 * std::sqrt(0.25 / n));
    }
    // Round r trained on the shards of rounds 1..r.
    const Checkpoint header = load_checkpoint_header(rec.checkpoint);
    const json state = json::parse(header.trainer_state_json);
    EXPECT_EQ(state["data"].size(), static_cast<size_t>(round)) << state["data"].dump();
    const json config = json::parse(header.train_config_json);
    EXPECT_EQ(config["warm_start"].get<std::string>(),
              round == 1 ? std::string() : path("run/round-" + std::to_string(round - 1) + ".h5"));
  }
  expect_same_weights(path("run/final.h5"), path("run/round-3.h5"));
  // The curve and the state file.
  const json curve = read_json(path("run/curve.json"));
  ASSERT_EQ(curve.size(), 3u);
  EXPECT_DOUBLE_EQ(curve[2]["accuracy"].get<double>(), 0.30000000000000004);
  EXPECT_DOUBLE_EQ(curve[1]["beta"].get<double>(), 0.5);
  const json state = read_json(path("run/state.json"));
  EXPECT_TRUE(state["finished"].get<bool>());
  EXPECT_EQ(state["rounds"].size(), 3u);
  // Nothing temporary is left behind.
  for (auto& e : fs::recursive_directory_iterator(path("run")))
    EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
  EXPECT_FALSE(fs::exists(path("run/round-3.partial.h5")));

  // A finished run is not recomputed; other options on the same folder are refused.
  const auto mtime = fs::last_write_time(path("run/final.h5"));
  int calls = 0;
  const DaggerResult again = run_dagger(o, [&](const std::string&, int) { return json{{"accuracy", ++calls}}; });
  EXPECT_EQ(calls, 0);
  EXPECT_EQ(again.rounds.size(), 3u);
  EXPECT_EQ(fs::last_write_time(path("run/final.h5")), mtime);
  DaggerOptions other = o;
  other.train.epochs = 2;
  EXPECT_THROW(run_dagger(other), std::runtime_error);
}

TEST_F(DaggerTest, BcRoundsAreAllOracle) {
  DaggerOptions o = tiny(ImitationAlgo::bc, path("bc"));
  o.rounds = 2;
  o.model = ModelKind::concat;
  const DaggerResult r = run_dagger(o);
  ASSERT_EQ(r.rounds.size(), 2u);
  for (const RoundRecord& rec : r.rounds) {
    EXPECT_DOUBLE_EQ(rec.beta, 1.0);
    EXPECT_EQ(rec.learner_steps, 0u);
    EXPECT_GT(rec.oracle_steps, 0u);
    EXPECT_TRUE(rec.eval.is_null());
    ASSERT_EQ(rec.shards.size(), 1u);
    dataset::ShardReader shard(rec.shards[0]);
    for (const auto& ep : shard.episodes()) {
      EXPECT_EQ(ep.round, rec.round);
      EXPECT_EQ(ep.beta, 1.0f);
    }
  }
  EXPECT_EQ(load_checkpoint_header(r.final_checkpoint).model_kind, "concat");
  EXPECT_NE(r.rounds[0].run_seed, r.rounds[1].run_seed);
}

// The run folder whose data a round's checkpoint was trained on (its first shard's folder).
fs::path trained_in(const std::string& checkpoint) {
  const json config = json::parse(load_checkpoint_header(checkpoint).train_config_json);
  return fs::path(config.at("data").at(0).get<std::string>()).parent_path().parent_path();
}

// DAgger's round 1 (beta 1) is BC's: a DAgger run pointed at a finished BC run with the same
// options copies that round and still ends with the weights of a run that trained round 1
// itself; a BC run with another learning rate is not used.
TEST_F(DaggerTest, CopiesRoundOneFromABcRunWithTheSameOptions) {
  DaggerOptions bc = tiny(ImitationAlgo::bc, path("bc"));
  bc.rounds = 2;
  run_dagger(bc);
  DaggerOptions other_bc = bc;
  other_bc.train.lr = bc.train.lr / 2;
  other_bc.out_dir = path("bc-other-lr");
  run_dagger(other_bc);

  DaggerOptions alone = tiny(ImitationAlgo::dagger, path("alone"));
  alone.rounds = 2;
  const DaggerResult a = run_dagger(alone);
  DaggerOptions copying = alone;
  copying.out_dir = path("copying");
  copying.first_round_from = bc.out_dir;
  const DaggerResult c = run_dagger(copying);
  DaggerOptions refusing = alone;
  refusing.out_dir = path("refusing");
  refusing.first_round_from = other_bc.out_dir;
  const DaggerResult r = run_dagger(refusing);

  EXPECT_EQ(trained_in(c.rounds[0].checkpoint), fs::path(bc.out_dir));        // copied
  EXPECT_EQ(trained_in(c.rounds[1].checkpoint), fs::path(copying.out_dir));   // then its own
  EXPECT_EQ(trained_in(r.rounds[0].checkpoint), fs::path(refusing.out_dir));  // trained itself
  expect_same_weights(c.rounds[0].checkpoint, a.rounds[0].checkpoint);
  expect_same_weights(c.final_checkpoint, a.final_checkpoint);
  expect_same_weights(r.final_checkpoint, a.final_checkpoint);
  EXPECT_GT(c.rounds[1].learner_steps, 0u);  // round 2 is DAgger's own
}

// Relabelling reaches every round's training, is recorded with the run, and a rerun with
// another share is refused rather than mixed into the same folder.
TEST_F(DaggerTest, RelabelReachesEveryRoundsTraining) {
  DaggerOptions o = tiny(ImitationAlgo::dagger, path("relabel"));
  o.rounds = 2;
  o.train.relabel = 0.5;
  const DaggerResult r = run_dagger(o);
  ASSERT_EQ(r.rounds.size(), 2u);
  for (const RoundRecord& rec : r.rounds)
    EXPECT_EQ(TrainOptions::from_json(load_checkpoint_header(rec.checkpoint).train_config_json).config.relabel, 0.5)
        << rec.checkpoint;
  EXPECT_EQ(read_json(fs::path(o.out_dir) / "state.json")["options"]["settings"]["relabel"], 0.5);
  o.train.relabel = 0.25;
  EXPECT_THROW(run_dagger(o), std::exception);
  o.train.relabel = 2;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

// Several instructions per training frame reach every round's training and the run's record.
TEST_F(DaggerTest, FrameInstructionsReachEveryRoundsTraining) {
  DaggerOptions o = tiny(ImitationAlgo::dagger, path("frame-instructions"));
  o.rounds = 2;
  o.train.frame_instructions = 3;
  const DaggerResult r = run_dagger(o);
  ASSERT_EQ(r.rounds.size(), 2u);
  for (const RoundRecord& rec : r.rounds)
    EXPECT_EQ(TrainOptions::from_json(load_checkpoint_header(rec.checkpoint).train_config_json).config.frame_instructions,
              3)
        << rec.checkpoint;
  EXPECT_EQ(read_json(fs::path(o.out_dir) / "state.json")["options"]["settings"]["frame_instructions"], 3);
  o.train.frame_instructions = 2;
  EXPECT_THROW(run_dagger(o), std::exception);
  o.train.frame_instructions = 0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

// --encoder-from reaches round 1's training alone (the later rounds continue from the round
// before) and the run's record; only ga-lstm takes it.
TEST_F(DaggerTest, EncoderFromStartsRoundOneOfARecurrentRun) {
  DaggerOptions ga = tiny(ImitationAlgo::bc, path("ga"));
  ga.rounds = 1;
  const std::string encoder = run_dagger(ga).rounds.at(0).checkpoint;
  DaggerOptions o = tiny(ImitationAlgo::dagger, path("lstm"));
  o.model = ModelKind::ga_lstm;
  o.train = o.train.whole_episodes();
  o.rounds = 2;
  o.encoder_from = encoder;
  const DaggerResult r = run_dagger(o);
  ASSERT_EQ(r.rounds.size(), 2u);
  const TrainOptions first = TrainOptions::from_json(load_checkpoint_header(r.rounds[0].checkpoint).train_config_json);
  const TrainOptions second = TrainOptions::from_json(load_checkpoint_header(r.rounds[1].checkpoint).train_config_json);
  EXPECT_EQ(first.encoder_from, encoder);
  EXPECT_TRUE(first.warm_start.empty());
  EXPECT_TRUE(second.encoder_from.empty());
  EXPECT_EQ(second.warm_start, r.rounds[0].checkpoint);
  EXPECT_EQ(read_json(fs::path(o.out_dir) / "state.json")["options"]["encoder_from"], encoder);
  EXPECT_FALSE(tiny(ImitationAlgo::dagger, "x").to_json().contains("encoder_from"));
  DaggerOptions bad = tiny(ImitationAlgo::dagger, path("bad"));
  bad.encoder_from = encoder;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

// --warm-start: round 1 starts from a checkpoint of the same model (a curriculum: an easy
// run's network for a medium run), each later round from the round before.
TEST_F(DaggerTest, WarmStartStartsRoundOneFromACheckpoint) {
  DaggerOptions easy = tiny(ImitationAlgo::dagger, path("easy"));
  easy.rounds = 1;
  const std::string start = run_dagger(easy).rounds.at(0).checkpoint;
  DaggerOptions o = tiny(ImitationAlgo::dagger, path("medium"));
  o.mode = Mode::Medium;
  o.rounds = 2;
  o.warm_start = start;
  const DaggerResult r = run_dagger(o);
  ASSERT_EQ(r.rounds.size(), 2u);
  auto started_from = [](const std::string& checkpoint) {
    return TrainOptions::from_json(load_checkpoint_header(checkpoint).train_config_json).warm_start;
  };
  EXPECT_EQ(started_from(r.rounds[0].checkpoint), start);
  EXPECT_EQ(started_from(r.rounds[1].checkpoint), r.rounds[0].checkpoint);
  EXPECT_EQ(read_json(fs::path(o.out_dir) / "state.json")["options"]["warm_start"], start);
  EXPECT_FALSE(tiny(ImitationAlgo::dagger, "x").to_json().contains("warm_start"));
  // Another model's checkpoint is refused by the round's training, naming the file.
  DaggerOptions lstm = tiny(ImitationAlgo::dagger, path("lstm"));
  lstm.model = ModelKind::ga_lstm;
  lstm.train = lstm.train.whole_episodes();
  lstm.rounds = 1;
  lstm.warm_start = start;
  try {
    run_dagger(lstm);
    ADD_FAILURE() << "a ga checkpoint started a ga-lstm run";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find(start), std::string::npos) << e.what();
  }
  bool generated = false;
  if (fs::exists(path("lstm")))
    for (const auto& e : fs::recursive_directory_iterator(path("lstm"))) generated |= e.path().extension() == ".h5";
  EXPECT_FALSE(generated) << "refused before round 1 generated its episodes";
  lstm.encoder_from = start;
  EXPECT_THROW(lstm.validate(), std::invalid_argument) << "--encoder-from beside --warm-start";
}

// A run's options carry their schema and every setting; a record of schema 1 (flat, the
// settings at their then defaults left out) reads as the same options, and one made with a
// setting since removed is refused by name.
TEST_F(DaggerTest, RunRecordsCarryTheirSchemaAndEarlierOnesMigrate) {
  DaggerOptions o = tiny(ImitationAlgo::dagger, path("schema"));
  const json now = o.to_json();
  EXPECT_EQ(now.at("schema"), kRecordSchema);
  EXPECT_EQ(now.at("settings"), o.train.to_json());
  EXPECT_EQ(migrate_options_record(now), now);
  json v1 = {{"algo", "dagger"}, {"model", "ga"}, {"mode", "easy"}, {"rounds", o.rounds},
             {"episodes_per_round", o.episodes_per_round}, {"epochs", o.train.epochs}, {"seed", o.seed},
             {"oracle", "direct"}, {"env", o.env.to_json()}, {"batch", o.train.batch}, {"lr", o.train.lr},
             {"loss", "huber"}, {"mirror", false}, {"val_fraction", o.train.val_fraction}};
  EXPECT_EQ(migrate_options_record(v1), now);
  json relabelled = v1;
  relabelled["relabel"] = 0.5;
  relabelled["frame_instructions"] = 4;
  o.train.relabel = 0.5;
  o.train.frame_instructions = 4;
  EXPECT_EQ(migrate_options_record(relabelled), o.to_json());
  const json removed_settings = {
      {"previous_action", true}, {"lr_end", 1e-4}, {"learner_actions", "sample"}, {"relabel_draw", "object"}};
  for (const auto& [key, value] : removed_settings.items()) {
    json removed = v1;
    removed[key] = value;
    try {
      migrate_options_record(removed);
      FAIL() << key << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  json newer = now;
  newer["schema"] = kRecordSchema + 1;
  EXPECT_THROW(migrate_options_record(newer), std::invalid_argument);
}

// A run folder left by the code before the record schema (tests/fixtures/v1-run: killed
// after round 1 of 2, its options in the flat version-1 form) resumes when its command is
// run again, now spelled without the tuning flags that have become the defaults.
TEST_F(DaggerTest, ARunFolderOfTheEarlierSchemaResumes) {
  const fs::path dir = path("v1");
  fs::create_directories(dir);
  fs::copy(fs::path(RAYGATE_SOURCE_DIR) / "tests/fixtures/v1-run", dir / "run", fs::copy_options::recursive);
  auto bytes = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const std::string round1 = bytes(dir / "run/round-1.h5");
  const std::string command = "cd " + dir.string() + " && " + RAYGATE_BINARY +
                              " dagger --algo bc --model ga --mode easy --rounds 2 --episodes-per-round 3 --epochs 1"
                              " --width 64 --height 48 --threads 1 --seed 3 --eval-episodes 2 --out run"
                              " >out.txt 2>err.txt";
  const int status = std::system(command.c_str());
  const std::string err = bytes(dir / "err.txt");
  ASSERT_EQ(WEXITSTATUS(status), 0) << err;
  EXPECT_NE(err.find("resuming run after round 1 of 2"), std::string::npos) << err;
  const json state = read_json(dir / "run/state.json");
  EXPECT_EQ(state.at("schema"), kRecordSchema);
  EXPECT_EQ(state.at("options").at("schema"), kRecordSchema);
  EXPECT_EQ(state.at("rounds").size(), 2u);
  EXPECT_TRUE(state.at("finished").get<bool>());
  EXPECT_TRUE(fs::exists(dir / "run/final.h5"));
  EXPECT_EQ(bytes(dir / "run/round-1.h5"), round1) << "round 1 is kept as the earlier code left it";
  // Another setting than the run's is still refused.
  const int other = std::system((command.substr(0, command.find(" >out")) + " --relabel 0.25 >/dev/null 2>&1").c_str());
  EXPECT_NE(WEXITSTATUS(other), 0);
}

// ---- kill -9 and resume, through the command line ----------------------------------------

pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  pid_t pid = fork();
  if (pid == 0) {
    FILE* f = std::freopen(log.c_str(), "w", stderr);
    (void)f;
    std::freopen("/dev/null", "w", stdout);
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

std::vector<std::string> dagger_args(const std::string& out) {
  return {RAYGATE_BINARY, "dagger", "--algo", "dagger", "--model", "ga", "--mode", "easy", "--rounds", "2",
          "--episodes-per-round", "8", "--epochs", "2", "--seed", "9", "--threads", "2", "--eval-episodes", "4",
          "--width", "64", "--height", "48", "--batch", "8", "--out", out};
}

// Kills a run with SIGKILL once `ready(run_dir)` holds, then reruns it to the end.
void kill_and_resume(const fs::path& killed, const std::function<bool(const fs::path&)>& ready, const char* what,
                     const std::string& expect_in_log) {
  const std::string log = killed.string() + ".log";
  pid_t pid = spawn(dagger_args(killed.string()), log);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(300);
  bool hit = false;
  while (std::chrono::steady_clock::now() < deadline) {
    if (ready(killed)) {
      hit = true;
      break;
    }
    int status;
    if (waitpid(pid, &status, WNOHANG) == pid) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(hit) << "the run ended before " << what;
  kill(pid, SIGKILL);
  EXPECT_EQ(wait_exit(pid), -SIGKILL);
  ASSERT_FALSE(fs::exists(killed / "final.h5"));

  ASSERT_EQ(wait_exit(spawn(dagger_args(killed.string()), log + "2")), 0);
  std::ifstream in(log + "2");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("resuming"), std::string::npos) << text;
  EXPECT_NE(text.find(expect_in_log), std::string::npos) << text;
  EXPECT_EQ(read_json(killed / "state.json")["rounds"].size(), 2u);
}

// Two kills: between rounds (after round 1's state file), and inside round 2's training
// (after its first epoch's checkpoint). Both resumed runs end with the uninterrupted run's
// weights and curve.
TEST_F(DaggerTest, ResumesAfterKillToTheSameWeights) {
  const fs::path whole = dir_ / "whole";
  ASSERT_EQ(wait_exit(spawn(dagger_args(whole.string()), (dir_ / "whole.log").string())), 0);
  kill_and_resume(dir_ / "between", [](const fs::path& run) { return fs::exists(run / "state.json"); },
                  "round 1 finished", "resuming " + (dir_ / "between").string() + " after round 1");
  kill_and_resume(
      dir_ / "inside",
      [](const fs::path& run) {
        const fs::path partial = run / "round-2.partial.h5";
        if (!fs::exists(partial)) return false;
        try {
          return load_checkpoint_header(partial.string()).epoch >= 1;
        } catch (const std::exception&) {
          return false;
        }
      },
      "round 2's first epoch", "training 2 epochs over 2 shards (resuming)");
  for (const char* run : {"between", "inside"}) {
    SCOPED_TRACE(run);
    expect_same_weights((dir_ / run / "final.h5").string(), (whole / "final.h5").string());
    EXPECT_EQ(read_json(dir_ / run / "curve.json"), read_json(whole / "curve.json"));
  }
}

// `raygate dagger --first-round-from`: copies round 1 from a BC run of the same flags, and
// says why not when the flags differ (and then trains its own round 1).
TEST_F(DaggerTest, FirstRoundFromOnTheCommandLine) {
  const fs::path bc = dir_ / "cli-bc", other = dir_ / "cli-bc-other";
  // dagger_args with flag=value pairs set (replaced where present, else added).
  auto with = [](std::vector<std::string> args, const std::vector<std::pair<std::string, std::string>>& set) {
    for (const auto& [flag, value] : set) {
      auto at = std::find(args.begin(), args.end(), flag);
      if (at != args.end()) *(at + 1) = value;
      else args.insert(args.end() - 2, {flag, value});  // before --out RUN_DIR
    }
    return args;
  };
  ASSERT_EQ(wait_exit(spawn(with(dagger_args(bc.string()), {{"--algo", "bc"}}), (dir_ / "cli-bc.log").string())), 0);
  ASSERT_EQ(wait_exit(spawn(with(dagger_args(other.string()), {{"--algo", "bc"}, {"--lr", "0.0005"}}),
                            (dir_ / "cli-bc-other.log").string())),
            0);
  // The same BC run through the other GEMM kernel: the same options, other weights.
  const fs::path other_kernel = dir_ / "cli-bc-other-kernel";
  const char* other_gemm = nn::gemm_backend() == nn::GemmBackend::eigen ? "openblas" : "eigen";
  setenv("RAYGATE_GEMM", other_gemm, 1);
  const int other_kernel_exit = wait_exit(
      spawn(with(dagger_args(other_kernel.string()), {{"--algo", "bc"}}), (dir_ / "cli-bc-other-kernel.log").string()));
  unsetenv("RAYGATE_GEMM");
  ASSERT_EQ(other_kernel_exit, 0);
  auto slurp = [](const fs::path& p) {
    std::ifstream f(p);
    return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  };
  const fs::path copying = dir_ / "cli-copying", refusing = dir_ / "cli-refusing";
  const fs::path refusing_kernel = dir_ / "cli-refusing-kernel";
  const auto refusing_kernel_args =
      with(dagger_args(refusing_kernel.string()), {{"--first-round-from", other_kernel.string()}});
  ASSERT_EQ(wait_exit(spawn(refusing_kernel_args, refusing_kernel.string() + ".log")), 0);
  const std::string kernel_refusal = "not copying round 1 from " + other_kernel.string() +
                                     ": it trained with another GEMM kernel than " +
                                     nn::gemm_backend_name(nn::gemm_backend());
  EXPECT_NE(slurp(refusing_kernel.string() + ".log").find(kernel_refusal), std::string::npos);
  EXPECT_EQ(trained_in((refusing_kernel / "round-1.h5").string()), refusing_kernel);
  ASSERT_EQ(wait_exit(spawn(with(dagger_args(copying.string()), {{"--first-round-from", bc.string()}}),
                            copying.string() + ".log")),
            0);
  ASSERT_EQ(wait_exit(spawn(with(dagger_args(refusing.string()), {{"--first-round-from", other.string()}}),
                            refusing.string() + ".log")),
            0);
  EXPECT_NE(slurp(copying.string() + ".log").find("the same as BC's round 1, copied from " + bc.string()),
            std::string::npos);
  EXPECT_NE(slurp(refusing.string() + ".log")
                .find("not copying round 1 from " + other.string() + ": its options are not these with algo bc"),
            std::string::npos);
  EXPECT_EQ(trained_in((copying / "round-1.h5").string()), bc);
  EXPECT_EQ(trained_in((refusing / "round-1.h5").string()), refusing);
  expect_same_weights((copying / "final.h5").string(), (refusing / "final.h5").string());
}

}  // namespace
}  // namespace raygate::train
