#include "train/train_config.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>

namespace raygate::train {
namespace {

using nlohmann::json;

std::string number_text(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

std::string range_text(const Setting& s) {
  return std::string(s.low_open ? "(" : "[") + number_text(s.low) + ", " + number_text(s.high) + (s.high_open ? ")" : "]");
}

void check_range(const Setting& s, double v) {
  if (!std::isfinite(v) || v < s.low || (s.low_open && v == s.low) || v > s.high || (s.high_open && v == s.high))
    throw SettingError(s.key, " must be in " + range_text(s) + ", got " + number_text(v));
}

// JSON -> a setting's value, refusing a wrong type, a fraction for a whole number, or a value
// out of range (never truncated or wrapped).
void read(const Setting& s, const json& v, double& out) {
  if (!v.is_number()) throw SettingError(s.key, " must be a number, got " + v.dump());
  out = v.get<double>();
  check_range(s, out);
}
void read(const Setting& s, const json& v, int& out) {
  if (!v.is_number_integer()) throw SettingError(s.key, " must be a whole number, got " + v.dump());
  if (v.is_number_unsigned() ? v.get<uint64_t>() > uint64_t(std::numeric_limits<int>::max())
                             : v.get<int64_t>() < std::numeric_limits<int>::min() ||
                                   v.get<int64_t>() > std::numeric_limits<int>::max())
    throw SettingError(s.key, " must be in " + range_text(s) + ", got " + v.dump());
  out = v.get<int>();
  check_range(s, out);
}
void read(const Setting& s, const json& v, bool& out) {
  if (!v.is_boolean()) throw SettingError(s.key, " must be true or false, got " + v.dump());
  out = v.get<bool>();
}
void read(const Setting& s, const json& v, LossKind& out) {
  if (!v.is_string()) throw SettingError(s.key, " must be \"cross-entropy\" or \"huber\", got " + v.dump());
  try {
    out = parse_loss_kind(v.get<std::string>());
  } catch (const std::invalid_argument&) {
    throw SettingError(s.key, " must be \"cross-entropy\" or \"huber\", got " + v.dump());
  }
}

json value_json(LossKind v) { return loss_kind_name(v); }
template <class T>
json value_json(const T& v) {
  return v;
}

void check(const Setting& s, double v) { check_range(s, v); }
void check(const Setting& s, int v) { check_range(s, v); }
void check(const Setting&, bool) {}
void check(const Setting&, LossKind) {}

}  // namespace

TrainConfig TrainConfig::paper() {
  TrainConfig c;
  c.loss = LossKind::huber;
  c.lr = 7e-4;
  c.batch = 32;
  c.epochs = 10;
  c.mirror = false;
  c.relabel = 0;
  c.frame_instructions = 1;
  c.drop_repeats = false;
  return c;
}

TrainConfig TrainConfig::whole_episodes() const {
  TrainConfig c = *this;
  c.relabel = 0;
  c.frame_instructions = 1;
  c.drop_repeats = false;
  return c;
}

TrainConfig TrainConfig::recurrent() {
  TrainConfig c = TrainConfig().whole_episodes();
  c.epochs = 12;
  return c;
}

void TrainConfig::require_whole_episodes() const {
  const std::string why = " it cuts episodes apart, and ga-lstm trains on whole episodes";
  if (frame_instructions != 1) throw SettingError("frame_instructions", " must be 1:" + why);
  if (drop_repeats) throw SettingError("drop_repeats", " must be off:" + why);
}

void TrainConfig::validate() const {
  each_setting([&](const Setting& s, auto member) { check(s, this->*member); });
}

json TrainConfig::to_json() const {
  json j = json::object();
  each_setting([&](const Setting& s, auto member) { j[s.key] = value_json(this->*member); });
  return j;
}

void TrainConfig::set(const std::string& key, const json& value) {
  bool found = false;
  each_setting([&](const Setting& s, auto member) {
    if (key != s.key) return;
    read(s, value, this->*member);
    found = true;
  });
  if (!found) throw SettingError(key, " is not a training setting");
}

TrainConfig TrainConfig::from_json(const json& j, const TrainConfig& base) {
  if (!j.is_object()) throw std::invalid_argument("training settings must be a JSON object, got " + j.dump());
  TrainConfig c = base;
  for (const auto& [key, value] : j.items()) c.set(key, value);
  return c;
}

bool is_setting(const std::string& key) {
  bool found = false;
  TrainConfig::each_setting([&](const Setting& s, auto) { found = found || key == s.key; });
  return found;
}

std::string flag_of(const std::string& key) {
  std::string flag = "--" + key;
  for (char& c : flag)
    if (c == '_') c = '-';
  return flag;
}

json migrate_v1_settings(const json& v1) {
  // Version 1's defaults, for the keys its records left out.
  json settings = {{"loss", "huber"}, {"lr", 1e-4},     {"batch", 32},        {"epochs", 10},
                   {"alpha", 0.99},   {"eps", 1e-8},    {"mirror", false},    {"relabel", 0.0},
                   {"frame_instructions", 1}, {"drop_repeats", false}, {"val_fraction", 0.1}};
  for (const auto& [key, value] : v1.items())
    if (settings.contains(key)) settings[key] = value;
  // Settings removed in version 2 (docs/notes: no measured gain), with their neutral value.
  static const json removed = {{"lr_end", 0.0},       {"relabel_draw", "instruction"}, {"previous_action", false},
                               {"momentum", 0.0},     {"centered", false},             {"learner_actions", "greedy"}};
  for (const auto& [key, neutral] : removed.items())
    if (v1.contains(key) && v1.at(key) != neutral)
      throw std::invalid_argument("recorded with " + key + " " + v1.at(key).dump() +
                                  ", a setting this raygate no longer has (docs/notes/2026-12-20-removed-settings.md)");
  return settings;
}

}  // namespace raygate::train
