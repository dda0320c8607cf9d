#pragma once
// An experiment preset (data/experiments/NAME.json): the grid of the accuracy table and how
// each cell is run. Every key is documented in docs/experiments.md; unknown keys are an
// error, missing keys keep these defaults (the training settings: TrainConfig's).
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/per_mode.hpp"
#include "generator/config.hpp"
#include "train/train_config.hpp"

namespace raygate::eval {

struct ExperimentConfig {
  std::string name = "experiment";
  std::vector<std::string> algos{"bc", "dagger"};
  std::vector<std::string> models{"concat", "ga"};
  std::vector<std::string> modes{"easy"};
  // The PerMode keys take one value or one per mode (eval/per_mode.hpp).
  PerMode<int> rounds{4};
  PerMode<int> episodes_per_round{300};
  int eval_episodes = 100;        // per cell and split, at the end
  int curve_eval_episodes = 100;  // MT episodes after each round (0: no curve)
  uint64_t seed = 1;              // run seed (train maps) and evaluation seed
  // The seeds every cell runs at, once each (a table across seeds); empty: `seed` alone. The
  // cells at `seed` keep their plain folder names, so a table grown from one seed to several
  // finds the cells it has.
  std::vector<uint64_t> seeds;
  PerMode<std::string> oracle{"direct"};  // labels and the upper-bound row: direct | scan
  PerMode<double> oracle_margin{8};       // the oracle's clearance beyond reach (EnvConfig::oracle_margin)
  std::string actions = "sample"; // how the evaluated networks act: sample (and greedy too) | greedy
  // The training settings, each key one value or one per mode (train/train_config.hpp).
  PerMode<train::TrainConfig> train;
  EnvConfig env;                  // image size etc.; default: the paper's 300x168

  // The seeds the cells run at: `seeds`, or `seed` when it is empty.
  std::vector<uint64_t> cell_seeds() const { return seeds.empty() ? std::vector<uint64_t>{seed} : seeds; }
  // This preset with one seed, s: the run and evaluation seed of its cells at s.
  ExperimentConfig at_seed(uint64_t s) const;
  // env with the mode's oracle_margin: what the mode's oracle and its cells' runs are built from.
  EnvConfig env_for(const std::string& mode) const;
  void validate() const;  // throws std::invalid_argument naming the bad key
  nlohmann::json to_json() const;
  static ExperimentConfig from_json(const nlohmann::json& j);
  static ExperimentConfig load(const std::string& path);  // throws naming the file
};

}  // namespace raygate::eval
