#include "app/training_flags.hpp"

#include <cstdio>
#include <type_traits>

namespace raygate::app {
namespace {

std::string number_text(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

}  // namespace

std::shared_ptr<TrainingFlags> add_training_flags(CLI::App& cmd, const std::string& epochs_help) {
  auto f = std::make_shared<TrainingFlags>();
  const train::TrainConfig paper = train::TrainConfig::paper();
  cmd.add_option("--recipe", f->recipe,
                 "Training settings the other flags start from: measured (the defaults shown, the best measured; "
                 "for ga-lstm without relabel, frame-instructions and drop-repeats, at " +
                     std::to_string(train::TrainConfig::recurrent().epochs) + " epochs; docs/training.md) | paper (the paper's: " +
                     train::loss_kind_name(paper.loss) + " loss, lr " + number_text(paper.lr) + ", batch " +
                     std::to_string(paper.batch) + ", " + std::to_string(paper.epochs) +
                     " epochs, no mirroring or relabelling, one instruction per frame; it collapses to always "
                     "moving forward, docs/training.md)")
      ->capture_default_str()
      ->check(CLI::IsMember({"measured", "paper"}));
  train::TrainConfig::each_setting([&](const train::Setting& s, auto member) {
    using T = std::remove_reference_t<decltype(f->values.*member)>;
    const std::string flag = train::flag_of(s.key);
    const std::string help = std::string(s.key) == "epochs" ? epochs_help : s.help;
    if constexpr (std::is_same_v<T, bool>) {
      const bool on = f->values.*member;
      cmd.add_flag(flag + ",!--no-" + flag.substr(2), f->values.*member,
                   help + " (default: " + (on ? "on; --no-" + flag.substr(2) + " turns it off" : "off") + ")");
    } else if constexpr (std::is_same_v<T, train::LossKind>) {
      cmd.add_option(flag, f->loss, help)->capture_default_str()->check(CLI::IsMember({"cross-entropy", "ce", "huber"}));
    } else {
      cmd.add_option(flag, f->values.*member, help)->capture_default_str();
    }
  });
  return f;
}

train::TrainConfig recipe_settings(const TrainingFlags& flags, train::ModelKind model) {
  if (flags.recipe == "paper") return train::TrainConfig::paper();
  return train::is_recurrent(model) ? train::TrainConfig::recurrent() : train::TrainConfig();
}

train::TrainConfig training_config(const CLI::App& cmd, const TrainingFlags& flags, train::ModelKind model) {
  return training_config(cmd, flags, recipe_settings(flags, model));
}

train::TrainConfig training_config(const CLI::App& cmd, const TrainingFlags& flags, const train::TrainConfig& base) {
  train::TrainConfig c = base;
  train::TrainConfig::each_setting([&](const train::Setting& s, auto member) {
    using T = std::remove_reference_t<decltype(c.*member)>;
    if (cmd.count(train::flag_of(s.key)) == 0) return;
    if constexpr (std::is_same_v<T, train::LossKind>)
      c.*member = train::parse_loss_kind(flags.loss == "ce" ? "cross-entropy" : flags.loss);
    else
      c.*member = flags.values.*member;
  });
  naming_flags([&] { c.validate(); });
  return c;
}

}  // namespace raygate::app
