// Experiment presets (eval/preset.hpp): the shipped presets, every key's reading and checks,
// per-mode values, and each cell's run options.
#include <gtest/gtest.h>

#include <string>

#include <nlohmann/json.hpp>

#include "eval/table.hpp"

namespace raygate::eval {
namespace {

TEST(ExperimentConfigTest, PresetsParseAndBadKeysFail) {
  for (const char* name : {"small", "full"}) {
    ExperimentConfig c = ExperimentConfig::load(std::string(RAYGATE_SOURCE_DIR) + "/data/experiments/" + name + ".json");
    EXPECT_EQ(c.name, name);
    EXPECT_EQ(c.algos.size(), 2u);
    EXPECT_EQ(c.models.size(), 2u);
  }
  // The small preset's cells are the full preset's easy cells with half the epochs (the
  // full table's easy column trains twice as long), option for option otherwise.
  const std::string dir = std::string(RAYGATE_SOURCE_DIR) + "/data/experiments/";
  const ExperimentConfig small = ExperimentConfig::load(dir + "small.json");
  const ExperimentConfig full = ExperimentConfig::load(dir + "full.json");
  EXPECT_EQ(small.modes, std::vector<std::string>{"easy"});
  EXPECT_EQ(full.modes, (std::vector<std::string>{"easy", "medium", "hard"}));
  for (const char* algo : {"bc", "dagger"})
    for (const char* model : {"concat", "ga"}) {
      const train::DaggerOptions small_cell = cell_options(small, algo, model, "easy", "run", 1, false);
      train::DaggerOptions full_cell = cell_options(full, algo, model, "easy", "run", 1, false);
      EXPECT_EQ(full_cell.train.epochs, 2 * small_cell.train.epochs) << algo << " " << model;
      full_cell.train.epochs = small_cell.train.epochs;
      EXPECT_EQ(small_cell.to_json(), full_cell.to_json()) << algo << " " << model;
    }
  EXPECT_EQ(small.eval_episodes, full.eval_episodes);
  EXPECT_EQ(small.seed, full.seed);
  EXPECT_EQ(small.curve_eval_episodes, full.curve_eval_episodes);
  EXPECT_EQ(small.actions, full.actions);
  EXPECT_EQ(small.env.to_json(), full.env.to_json());
  EXPECT_TRUE(small.train.for_mode("easy").drop_repeats);
  EXPECT_FALSE(full.train.for_mode("medium").drop_repeats);
  EXPECT_FALSE(full.train.for_mode("hard").drop_repeats);
  // The small preset's settings are the defaults: a preset without those keys gets them.
  EXPECT_EQ(small.train.for_mode("easy"), train::TrainConfig());

  EXPECT_THROW(ExperimentConfig::from_json({{"rounds", 0}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"modes", {"easy", "extreme"}}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"epoch", 3}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"lr", -1}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"mirror", "yes"}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"mirror", true}, {"oracle", "scan"}}), std::invalid_argument);
  EXPECT_FALSE(ExperimentConfig::from_json({{"mirror", false}}).train.for_mode("easy").mirror);
  const train::TrainConfig defaults = ExperimentConfig::from_json(nlohmann::json::object()).train.for_mode("easy");
  EXPECT_EQ(defaults, train::TrainConfig()) << "a preset without training keys trains with the defaults";
  EXPECT_EQ(ExperimentConfig::from_json({{"relabel", 0.25}}).train.for_mode("easy").relabel, 0.25);
  EXPECT_THROW(ExperimentConfig::from_json({{"relabel", 1.5}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"relabel", "half"}}), std::invalid_argument);
  EXPECT_EQ(ExperimentConfig::from_json({{"frame_instructions", 2}}).train.for_mode("easy").frame_instructions, 2);
  EXPECT_THROW(ExperimentConfig::from_json({{"frame_instructions", 0}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"frame_instructions", 2.5}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"batch", 4294967304.0}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"batch", 4294967304}}), std::invalid_argument) << "never wrapped to 8";
  EXPECT_EQ(cell_options(ExperimentConfig::from_json({{"frame_instructions", 2}}), "dagger", "ga", "easy", "run", 2,
                         false).train.frame_instructions,
            2);
  EXPECT_EQ(cell_options(ExperimentConfig::from_json({{"loss", "huber"}}), "bc", "ga", "easy", "run", 2, false).train.loss,
            train::LossKind::huber);
  // Settings removed for want of a measured gain are refused by name.
  for (const char* removed : {"lr_end", "relabel_draw", "previous_action", "learner_actions", "momentum", "centered"}) {
    try {
      ExperimentConfig::from_json({{removed, 1}});
      ADD_FAILURE() << removed << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(removed), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("no longer"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(ExperimentConfig::from_json(nlohmann::json::object()).actions, "sample");
  EXPECT_EQ(ExperimentConfig::from_json({{"actions", "greedy"}}).actions, "greedy");
  EXPECT_THROW(ExperimentConfig::from_json({{"actions", "random"}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"actions", true}}), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::load("/nonexistent/x.json"), std::runtime_error);

  // Each mode its own oracle and mirror; one value where all modes agree.
  const nlohmann::json by_mode = {{"modes", {"easy", "hard"}},
                                  {"oracle", {{"easy", "direct"}, {"hard", "scan"}}},
                                  {"mirror", {{"easy", true}, {"hard", false}}}};
  ExperimentConfig m = ExperimentConfig::from_json(by_mode);
  EXPECT_EQ(m.oracle.for_mode("easy"), "direct");
  EXPECT_EQ(m.oracle.for_mode("hard"), "scan");
  EXPECT_TRUE(m.train.for_mode("easy").mirror);
  EXPECT_FALSE(m.train.for_mode("hard").mirror);
  EXPECT_EQ(m.to_json()["oracle"], by_mode["oracle"]);
  EXPECT_EQ(m.to_json()["mirror"], by_mode["mirror"]);
  EXPECT_EQ(ExperimentConfig::from_json(m.to_json()).to_json(), m.to_json());
  m.modes = {"easy"};
  EXPECT_EQ(m.to_json()["oracle"], "direct");
  EXPECT_EQ(m.to_json()["mirror"], true);
  EXPECT_EQ(ExperimentConfig::from_json({{"oracle", "scan"}, {"mirror", false}}).oracle.for_mode("easy"), "scan");
  EXPECT_THROW(ExperimentConfig::from_json({{"oracle", "scan"}}), std::invalid_argument)
      << "mirroring is on by default, and the scan oracle's labels are not mirror-symmetric";
  nlohmann::json bad = by_mode;
  bad["oracle"] = {{"easy", "direct"}};  // hard names no variant
  EXPECT_THROW(ExperimentConfig::from_json(bad), std::invalid_argument);
  bad["oracle"] = {{"easy", "direct"}, {"hard", "scan"}, {"medium", "scan"}};  // medium is not in modes
  EXPECT_THROW(ExperimentConfig::from_json(bad), std::invalid_argument);
  bad["oracle"] = {{"easy", "direct"}, {"hard", "guess"}};
  EXPECT_THROW(ExperimentConfig::from_json(bad), std::invalid_argument);
  bad = by_mode;
  bad["mirror"] = true;  // the hard cells would mirror scan labels
  EXPECT_THROW(ExperimentConfig::from_json(bad), std::invalid_argument);
  bad["mirror"] = {{"easy", true}, {"hard", "no"}};
  EXPECT_THROW(ExperimentConfig::from_json(bad), std::invalid_argument);

  // drop_repeats per mode, as mirror; the run of each cell gets its mode's value.
  nlohmann::json repeats = by_mode;
  repeats["drop_repeats"] = {{"easy", true}, {"hard", false}};
  const ExperimentConfig r = ExperimentConfig::from_json(repeats);
  EXPECT_TRUE(r.train.for_mode("easy").drop_repeats);
  EXPECT_FALSE(r.train.for_mode("hard").drop_repeats);
  EXPECT_EQ(r.to_json()["drop_repeats"], repeats["drop_repeats"]);
  EXPECT_EQ(ExperimentConfig::from_json(r.to_json()).to_json(), r.to_json());
  EXPECT_TRUE(ExperimentConfig::from_json(nlohmann::json::object()).train.for_mode("easy").drop_repeats);
  EXPECT_FALSE(ExperimentConfig::from_json({{"drop_repeats", false}}).train.for_mode("easy").drop_repeats);
  repeats["drop_repeats"] = {{"easy", true}};  // hard names no value
  EXPECT_THROW(ExperimentConfig::from_json(repeats), std::invalid_argument);
  repeats["drop_repeats"] = {{"easy", true}, {"hard", 0}};
  EXPECT_THROW(ExperimentConfig::from_json(repeats), std::invalid_argument);
  EXPECT_THROW(ExperimentConfig::from_json({{"drop_repeats", "yes"}}), std::invalid_argument);
  // episodes_per_round per mode, a whole number of at least 1 for each.
  nlohmann::json episodes = by_mode;
  episodes["episodes_per_round"] = {{"easy", 100}, {"hard", 400}};
  const ExperimentConfig e = ExperimentConfig::from_json(episodes);
  EXPECT_EQ(e.episodes_per_round.for_mode("easy"), 100);
  EXPECT_EQ(e.episodes_per_round.for_mode("hard"), 400);
  EXPECT_EQ(e.to_json()["episodes_per_round"], episodes["episodes_per_round"]);
  EXPECT_EQ(cell_options(e, "bc", "concat", "hard", "run", 1, false).episodes_per_round, 400);
  EXPECT_EQ(cell_options(e, "bc", "concat", "easy", "run", 1, false).episodes_per_round, 100);
  EXPECT_EQ(ExperimentConfig::from_json({{"episodes_per_round", 7}}).episodes_per_round.for_mode("medium"), 7);
  // epochs too: e.g. medium with four times the episodes at fewer epochs.
  episodes["epochs"] = {{"easy", 15}, {"hard", 4}};
  const ExperimentConfig ep = ExperimentConfig::from_json(episodes);
  EXPECT_EQ(ep.train.for_mode("easy").epochs, 15);
  EXPECT_EQ(ep.train.for_mode("hard").epochs, 4);
  EXPECT_EQ(ep.to_json()["epochs"], episodes["epochs"]);
  EXPECT_EQ(cell_options(ep, "dagger", "ga", "hard", "run", 1, false).train.epochs, 4);
  EXPECT_EQ(ExperimentConfig::from_json({{"epochs", 3}}).train.for_mode("hard").epochs, 3);
  episodes["epochs"] = {{"easy", 15}, {"hard", -1}};
  try {  // the error names the mode whose value is wrong
    ExperimentConfig::from_json(episodes);
    ADD_FAILURE() << "epochs -1 for hard was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("epochs must be in [0, 100000], got -1 (hard)"), std::string::npos) << e.what();
  }
  episodes["epochs"] = {{"easy", 15}};
  EXPECT_THROW(ExperimentConfig::from_json(episodes), std::invalid_argument);
  episodes.erase("epochs");
  // rounds too: a mode whose curves still rise gets more rounds, the others keep their cells.
  episodes["rounds"] = {{"easy", 4}, {"hard", 6}};
  const ExperimentConfig rd = ExperimentConfig::from_json(episodes);
  EXPECT_EQ(rd.to_json()["rounds"], episodes["rounds"]);
  EXPECT_EQ(cell_options(rd, "dagger", "ga", "hard", "run", 1, false).rounds, 6);
  EXPECT_EQ(cell_options(rd, "bc", "ga", "easy", "run", 1, false).rounds, 4);
  EXPECT_EQ(ExperimentConfig::from_json({{"rounds", 3}}).to_json()["rounds"], 3);  // one value stays one value
  episodes["rounds"] = {{"easy", 4}, {"hard", 0}};
  try {
    ExperimentConfig::from_json(episodes);
    ADD_FAILURE() << "rounds 0 for hard was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rounds must be at least 1, not 0 (hard)"), std::string::npos) << e.what();
  }
  episodes.erase("rounds");
  // oracle_margin per mode reaches the mode's runs (and only theirs) through their EnvConfig.
  const nlohmann::json no_margin = episodes;
  episodes["oracle_margin"] = {{"easy", 8}, {"hard", 24}};
  const ExperimentConfig om = ExperimentConfig::from_json(episodes);
  EXPECT_EQ(om.to_json()["oracle_margin"], episodes["oracle_margin"]);
  EXPECT_EQ(cell_options(om, "dagger", "ga", "hard", "run", 1, false).env.oracle_margin, 24);
  EXPECT_EQ(cell_options(om, "dagger", "ga", "easy", "run", 1, false).to_json(),
            cell_options(ExperimentConfig::from_json(no_margin), "dagger", "ga", "easy", "run", 1, false).to_json())
      << "a mode at the default margin keeps its cells";
  episodes["oracle_margin"] = {{"easy", 8}, {"hard", -2}};
  try {
    ExperimentConfig::from_json(episodes);
    ADD_FAILURE() << "oracle_margin -2 for hard was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("oracle_margin must be in [0, room_size/4) (hard)"), std::string::npos)
        << e.what();
  }
  episodes.erase("oracle_margin");
  EXPECT_THROW(ExperimentConfig::from_json({{"env", {{"oracle_margin", 24}}}}), std::invalid_argument)
      << "a margin in env would be overridden by the per-mode key's 8";
  for (const nlohmann::json& bad_value : {nlohmann::json(0), nlohmann::json(2.5), nlohmann::json("400")}) {
    episodes["episodes_per_round"] = {{"easy", 100}, {"hard", bad_value}};
    EXPECT_THROW(ExperimentConfig::from_json(episodes), std::invalid_argument) << bad_value;
  }
  // Each cell's run gets its own mode's values.
  const train::DaggerOptions easy = cell_options(r, "dagger", "ga", "easy", "run", 2, false);
  const train::DaggerOptions hard = cell_options(r, "dagger", "ga", "hard", "run", 2, false);
  EXPECT_EQ(easy.oracle, "direct");
  EXPECT_TRUE(easy.train.mirror);
  EXPECT_TRUE(easy.train.drop_repeats);
  EXPECT_EQ(hard.oracle, "scan");
  EXPECT_FALSE(hard.train.mirror);
  EXPECT_FALSE(hard.train.drop_repeats);
  EXPECT_EQ(hard.mode, Mode::Hard);
  EXPECT_EQ(hard.algo, train::ImitationAlgo::dagger);
  ExperimentConfig c = ExperimentConfig::from_json({{"env", {{"width", 75}, {"height", 42}}}, {"rounds", 2}});
  EXPECT_EQ(c.env.width, 75);
  EXPECT_EQ(c.rounds.for_mode("easy"), 2);
  EXPECT_EQ(ExperimentConfig::from_json(c.to_json()).to_json(), c.to_json());
}


// The recurrent preset's cells are the full preset's DAgger GA cells with the recurrent
// network, its whole-episode settings and its own epochs, option for option otherwise, so
// its rows compare networks, not set-ups.
TEST(ExperimentConfigTest, TheRecurrentPresetIsTheFullGridsDaggerGaWithTheLstm) {
  const std::string dir = std::string(RAYGATE_SOURCE_DIR) + "/data/experiments/";
  const ExperimentConfig recurrent = ExperimentConfig::load(dir + "recurrent.json");
  const ExperimentConfig full = ExperimentConfig::load(dir + "full.json");
  EXPECT_EQ(recurrent.models, std::vector<std::string>{"ga-lstm"});
  EXPECT_EQ(recurrent.modes, full.modes);
  EXPECT_EQ(recurrent.cell_seeds(), (std::vector<uint64_t>{1, 2, 3}));
  EXPECT_EQ(cell_names(recurrent).size(), 9u);
  EXPECT_EQ(recurrent.eval_episodes, full.eval_episodes);
  EXPECT_EQ(recurrent.actions, full.actions);
  for (const std::string& mode : full.modes) {
    const train::DaggerOptions lstm = cell_options(recurrent, "dagger", "ga-lstm", mode, "run", 1, false);
    train::DaggerOptions ga = cell_options(full, "dagger", "ga", mode, "run", 1, false);
    EXPECT_EQ(lstm.model, train::ModelKind::ga_lstm);
    EXPECT_EQ(lstm.train.relabel, 0) << mode;
    EXPECT_EQ(lstm.train.frame_instructions, 1) << mode;
    EXPECT_FALSE(lstm.train.drop_repeats) << mode;
    ga.model = lstm.model;
    ga.train = ga.train.whole_episodes();
    ga.train.epochs = lstm.train.epochs;
    EXPECT_EQ(lstm.to_json(), ga.to_json()) << mode;
  }
}

}  // namespace
}  // namespace raygate::eval
