#pragma once
// The training settings' flags, shared by `raygate train` and `raygate dagger`: one flag per
// TrainConfig setting, made from its declaration (train/train_config.hpp), plus --recipe.
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "train/model_kind.hpp"
#include "train/train_config.hpp"

namespace raygate::app {

struct TrainingFlags {
  train::TrainConfig values;  // what the flags parsed into
  std::string loss = train::loss_kind_name(train::TrainConfig().loss);
  std::string recipe = "measured";
};

// Adds --recipe and one flag per setting to `cmd`; `epochs_help` replaces the epochs line.
std::shared_ptr<TrainingFlags> add_training_flags(CLI::App& cmd, const std::string& epochs_help);

// The settings --recipe names for `model`: the measured defaults (TrainConfig::recurrent() for
// ga-lstm) or the paper's.
train::TrainConfig recipe_settings(const TrainingFlags& flags, train::ModelKind model);

// The settings of a run: `base` (the recipe's, or a resumed run's), with every flag given on
// the command line on top. Throws std::invalid_argument naming the flag of a bad value.
train::TrainConfig training_config(const CLI::App& cmd, const TrainingFlags& flags, train::ModelKind model);
train::TrainConfig training_config(const CLI::App& cmd, const TrainingFlags& flags, const train::TrainConfig& base);

// Runs `f`, rethrowing a SettingError as one line that names its flag.
template <class F>
auto naming_flags(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const train::SettingError& e) {
    throw std::invalid_argument(train::flag_of(e.key()) + e.rest());
  }
}

}  // namespace raygate::app
