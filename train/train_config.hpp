#pragma once
// The training settings: one value type, nested in the trainer's options, the DAgger loop's
// options and the table's presets. Each setting is declared once, in each_setting(), and that
// one line drives its JSON key, its range check, its command-line flag and its help.
// The defaults are the measured best (docs/training.md); paper() is the paper's recipe.
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "train/loss.hpp"

namespace raygate::train {

// The version of the records that carry training settings (checkpoints' train_config, run
// folders' state.json, the table's cell records). Records without one are version 1 and are
// read through migrate_v1_settings().
inline constexpr int kRecordSchema = 2;

// A setting's declaration: JSON key (the flag is "--" + key with '-' for '_'), help, and the
// range a number must lie in (each end closed unless marked open).
struct Setting {
  const char* key;
  const char* help;
  double low = 0, high = 0;
  bool low_open = false, high_open = false;
};

// A bad setting: key() names it, so the command line can name its flag instead.
class SettingError : public std::invalid_argument {
 public:
  SettingError(std::string key, const std::string& rest)
      : std::invalid_argument(key + rest), key_(std::move(key)), rest_(rest) {}
  const std::string& key() const { return key_; }
  const std::string& rest() const { return rest_; }  // the message after the key

 private:
  std::string key_, rest_;
};

struct TrainConfig {
  LossKind loss = LossKind::cross_entropy;
  double lr = 4e-4;
  int batch = 8;
  int epochs = 4;
  double alpha = 0.99;
  double eps = 1e-8;
  bool mirror = true;
  double relabel = 0.5;
  int frame_instructions = 4;
  bool drop_repeats = true;
  double val_fraction = 0.05;

  // Calls visit(Setting, &TrainConfig::member) once per setting, in this order.
  template <class Visit>
  static void each_setting(Visit&& visit) {
    visit(Setting{"loss", "cross-entropy (on the logits) | huber (the paper's: softmax against the one-hot action, delta 1)"},
          &TrainConfig::loss);
    visit(Setting{"lr", "RMSProp learning rate", 0, 1e6, true}, &TrainConfig::lr);
    visit(Setting{"batch", "Minibatch size in states (larger than the data: all of it); under mpirun the whole batch, split over the ranks", 1, 1 << 20}, &TrainConfig::batch);
    visit(Setting{"epochs", "Epochs (train: in total, a resumed run counting those done; dagger: per round)", 0, 100000},
          &TrainConfig::epochs);
    visit(Setting{"alpha", "RMSProp smoothing constant", 0, 1, false, true}, &TrainConfig::alpha);
    visit(Setting{"eps", "RMSProp epsilon, added outside the square root as in PyTorch", 0, 1, true}, &TrainConfig::eps);
    visit(Setting{"mirror",
                  "Show each training state mirrored left-right (turn labels swapped) with probability 1/2 per epoch; "
                  "needs the direct oracle's labels, which are mirror-symmetric"},
          &TrainConfig::mirror);
    visit(Setting{"relabel",
                  "Share of training states (ga-lstm: whole episodes) shown, per epoch, with another training "
                  "instruction that picks out one object of the scene, labelled with the oracle's action towards that "
                  "object",
                  0, 1},
          &TrainConfig::relabel);
    visit(Setting{"frame_instructions",
                  "Instructions shown per training state: its own (or --relabel's) and up to N-1 more that pick out "
                  "one object of its scene, with the oracle's action towards it; the convolutions run once per state",
                  1, 64},
          &TrainConfig::frame_instructions);
    visit(Setting{"drop_repeats",
                  "Leave out states that repeat an earlier state of their episode (same frame and label): the rows a "
                  "looping learner records in a DAgger round"},
          &TrainConfig::drop_repeats);
    visit(Setting{"val_fraction", "Share of episodes held out for validation, chosen from the seed", 0, 1, false, true},
          &TrainConfig::val_fraction);
  }

  // The paper's recipe: Huber loss at lr 7e-4, batch 32, 10 epochs, no augmentation.
  static TrainConfig paper();
  // These settings without the per-state ones that cut an episode apart (frame_instructions,
  // drop_repeats) and without relabelling: what the recurrent network, which trains on whole
  // episodes, takes.
  TrainConfig whole_episodes() const;
  // The recurrent network's measured defaults: TrainConfig().whole_episodes() at 12 epochs, as
  // four undertrain it (docs/notes/2026-12-22-galstm-medium-prior.md).
  static TrainConfig recurrent();
  // Throws SettingError naming the first per-state setting that is on.
  void require_whole_episodes() const;

  // Throws SettingError naming the first setting out of its range.
  void validate() const;
  // Every setting, by key.
  nlohmann::json to_json() const;
  // Reads `j` over `base`: keys not given keep base's value; an unknown key, a value of the
  // wrong type or out of range is refused by name (SettingError). Version-2 keys only.
  static TrainConfig from_json(const nlohmann::json& j, const TrainConfig& base);
  // One setting from its JSON value, checked.
  void set(const std::string& key, const nlohmann::json& value);
  bool operator==(const TrainConfig& o) const { return to_json() == o.to_json(); }
  bool operator!=(const TrainConfig& o) const { return !(*this == o); }
};

// Whether `key` is a training setting.
bool is_setting(const std::string& key);

// "lr" -> "--lr", "frame_instructions" -> "--frame-instructions".
std::string flag_of(const std::string& key);

// The version-1 record's training keys (flat, some left out at their then default) as a
// version-2 settings object. The then defaults fill what is missing; a setting since removed
// is accepted at its neutral value and refused by name otherwise. Other keys are ignored.
nlohmann::json migrate_v1_settings(const nlohmann::json& v1);

}  // namespace raygate::train
