// Reading, checking and writing experiment presets.
#include "eval/preset.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>

#include "base/error_text.hpp"

namespace raygate::eval {
using nlohmann::json;

EnvConfig ExperimentConfig::env_for(const std::string& mode) const {
  EnvConfig e = env;
  e.oracle_margin = oracle_margin.for_mode(mode);
  return e;
}

ExperimentConfig ExperimentConfig::at_seed(uint64_t s) const {
  ExperimentConfig one = *this;
  one.seed = s;
  one.seeds.clear();
  return one;
}

void ExperimentConfig::validate() const {
  auto fail = [&](const std::string& what) { throw std::invalid_argument("experiment " + quoted(name) + ": " + what); };
  auto check_members = [&](const char* key, const std::vector<std::string>& v, std::set<std::string> allowed) {
    if (v.empty()) fail(std::string(key) + " is empty");
    std::set<std::string> seen;
    for (const std::string& s : v) {
      if (!allowed.count(s)) fail(std::string(key) + " has unknown value " + quoted(s));
      if (!seen.insert(s).second) fail(std::string(key) + " lists " + quoted(s) + " twice");
    }
  };
  // "KEY must be A or B, not 'x'" for the keys that take one of two words.
  auto check_either = [&](const char* key, const std::string& v, const char* a, const char* b) {
    if (v != a && v != b) fail(std::string(key) + " must be " + a + " or " + b + ", not " + quoted(v));
  };
  check_members("algos", algos, {"bc", "dagger"});
  check_members("models", models, {"concat", "ga", "ga-lstm"});
  check_members("modes", modes, {"easy", "medium", "hard"});
  for (const std::string& mode : modes) {  // each mode's own values of the per-mode keys
    const int mode_rounds = rounds.for_mode(mode);
    if (mode_rounds < 1) fail("rounds must be at least 1, not " + std::to_string(mode_rounds) + " (" + mode + ")");
    const int episodes = episodes_per_round.for_mode(mode);
    if (episodes < 1) fail("episodes_per_round must be at least 1, not " + std::to_string(episodes) + " (" + mode + ")");
    const std::string variant = oracle.for_mode(mode);
    check_either("oracle", variant, "direct", "scan");
    try {
      env_for(mode).validate();
      train.for_mode(mode).validate();
    } catch (const std::invalid_argument& e) {
      fail(std::string(e.what()) + " (" + mode + ")");
    }
    if (train.for_mode(mode).mirror && variant != "direct")
      fail("mirror needs the direct oracle (the scan oracle's search turns are one-sided), " + mode + " has " +
           quoted(variant));
  }
  if (eval_episodes < 1) fail("eval_episodes must be at least 1");
  if (curve_eval_episodes < 0) fail("curve_eval_episodes must not be negative");
  if (seed >= (uint64_t{1} << 32)) fail("seed must be below 2^32");
  std::set<uint64_t> seen_seeds;
  for (uint64_t s : seeds) {
    if (s >= (uint64_t{1} << 32)) fail("seeds must be below 2^32, not " + std::to_string(s));
    if (!seen_seeds.insert(s).second) fail("seeds lists " + std::to_string(s) + " twice");
  }
  check_either("actions", actions, "greedy", "sample");
  env.validate();
}

namespace {

// One value when every mode has the same, else an object naming each mode.
json per_mode_json(const std::vector<std::string>& modes, const std::function<json(const std::string&)>& value) {
  json by_mode = json::object();
  for (const std::string& mode : modes) by_mode[mode] = value(mode);
  for (const json& v : by_mode)
    if (v != *by_mode.begin()) return by_mode;
  return by_mode.empty() ? json() : *by_mode.begin();
}

template <typename T>
json per_mode_json(const std::vector<std::string>& modes, const PerMode<T>& key) {
  return per_mode_json(modes, [&](const std::string& mode) { return json(key.for_mode(mode)); });
}

}  // namespace

json ExperimentConfig::to_json() const {
  json j = {{"name", name}, {"algos", algos}, {"models", models}, {"modes", modes},
            {"rounds", per_mode_json(modes, rounds)}, {"episodes_per_round", per_mode_json(modes, episodes_per_round)},
            {"eval_episodes", eval_episodes}, {"curve_eval_episodes", curve_eval_episodes}, {"seed", seed},
            {"oracle", per_mode_json(modes, oracle)}, {"oracle_margin", per_mode_json(modes, oracle_margin)},
            {"actions", actions}, {"env", env.to_json()}};
  if (!seeds.empty()) j["seeds"] = seeds;  // absent for one seed, as before the key existed
  train::TrainConfig::each_setting([&](const train::Setting& s, auto) {
    j[s.key] = per_mode_json(modes, [&](const std::string& mode) { return train.for_mode(mode).to_json().at(s.key); });
  });
  return j;
}

namespace {

// An integer value of a preset's `key`. json::value would truncate 2.5 to 2 and wrap
// 4294967300 to 4 silently: both are refused here.
template <typename T>
T integer_value(const json& v, const char* key) {
  bool fits = v.is_number_integer();
  if (fits && v.is_number_unsigned())
    fits = v.get<uint64_t>() <= uint64_t(std::numeric_limits<T>::max());
  else if (fits)
    fits = v.get<int64_t>() >= int64_t(std::numeric_limits<T>::min()) &&
           (std::numeric_limits<T>::is_signed ? v.get<int64_t>() <= int64_t(std::numeric_limits<T>::max()) : true);
  if (!fits)
    throw std::invalid_argument(std::string("experiment config: ") + key + " must be a whole number in range, got " +
                                v.dump());
  return v.is_number_unsigned() ? T(v.get<uint64_t>()) : T(v.get<int64_t>());
}

// An integer key of a preset, or `fallback` when absent.
template <typename T>
T integer_key(const json& j, const char* key, T fallback) {
  return j.contains(key) ? integer_value<T>(j.at(key), key) : fallback;
}

// The modes a per-mode object names, each checked against `modes` and all of them present.
void require_every_mode(const json& v, const std::string& key, const std::vector<std::string>& modes) {
  for (const auto& [mode, value] : v.items())
    if (std::find(modes.begin(), modes.end(), mode) == modes.end())
      throw std::invalid_argument("experiment config: " + key + " names mode " + quoted(mode) + ", not in modes");
  for (const std::string& mode : modes)
    if (!v.contains(mode))
      throw std::invalid_argument("experiment config: " + key + " gives nothing for mode " + quoted(mode));
}

// A key that takes one value for every mode, or an object naming each mode of `modes`.
template <typename T>
void read_per_mode(const json& j, const char* key, const std::vector<std::string>& modes, PerMode<T>& out,
                   const std::function<T(const json&)>& read) {
  if (!j.contains(key)) return;
  const json& v = j.at(key);
  if (!v.is_object()) {
    out = PerMode<T>(read(v));
    return;
  }
  require_every_mode(v, key, modes);
  for (const std::string& mode : modes) out.by_mode[mode] = read(v.at(mode));
}

// The training settings: one value each, or one per mode, over TrainConfig's defaults.
PerMode<train::TrainConfig> read_training(const json& j, const std::vector<std::string>& modes) {
  train::TrainConfig every;
  for (const auto& [key, value] : j.items())
    if (train::is_setting(key) && !value.is_object()) every.set(key, value);
  PerMode<train::TrainConfig> out(every);
  for (const auto& [key, value] : j.items()) {
    if (!train::is_setting(key) || !value.is_object()) continue;
    require_every_mode(value, key, modes);
    for (const std::string& mode : modes) {
      train::TrainConfig& mode_config = out.by_mode.try_emplace(mode, every).first->second;
      try {
        mode_config.set(key, value.at(mode));
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument("experiment config: " + std::string(e.what()) + " (" + mode + ")");
      }
    }
  }
  return out;
}

// Keys of earlier versions, gone with the settings they set (no measured gain).
const std::set<std::string>& removed_keys() {
  static const std::set<std::string> keys = {"lr_end", "relabel_draw", "previous_action", "learner_actions",
                                             "momentum", "centered"};
  return keys;
}

}  // namespace

ExperimentConfig ExperimentConfig::from_json(const json& j) {
  if (!j.is_object()) throw std::invalid_argument("experiment config must be a JSON object");
  ExperimentConfig c;
  static const std::set<std::string> keys = {
      "name", "description", "algos", "models", "modes", "rounds", "episodes_per_round", "eval_episodes",
      "curve_eval_episodes", "seed", "seeds", "oracle", "oracle_margin", "actions", "env", "expected_minutes"};
  for (const auto& [key, value] : j.items()) {
    if (removed_keys().count(key))
      throw std::invalid_argument("experiment config: " + quoted(key) +
                                  " is a setting this raygate no longer has (docs/notes/2026-12-20-removed-settings.md)");
    if (!keys.count(key) && !train::is_setting(key))
      throw std::invalid_argument("experiment config has unknown key " + quoted(key));
  }
  try {
    c.name = j.value("name", c.name);
    c.algos = j.value("algos", c.algos);
    c.models = j.value("models", c.models);
    c.modes = j.value("modes", c.modes);
    read_per_mode<int>(j, "rounds", c.modes, c.rounds,
                       [](const json& v) { return integer_value<int>(v, "rounds"); });
    read_per_mode<int>(j, "episodes_per_round", c.modes, c.episodes_per_round,
                       [](const json& v) { return integer_value<int>(v, "episodes_per_round"); });
    c.eval_episodes = integer_key(j, "eval_episodes", c.eval_episodes);
    c.curve_eval_episodes = integer_key(j, "curve_eval_episodes", c.curve_eval_episodes);
    c.seed = integer_key(j, "seed", c.seed);
    if (j.contains("seeds")) {
      const json& v = j.at("seeds");
      if (!v.is_array() || v.empty())
        throw std::invalid_argument("experiment config: seeds must be a non-empty list of whole numbers, got " +
                                    v.dump());
      for (const json& s : v) c.seeds.push_back(integer_value<uint64_t>(s, "seeds"));
    }
    read_per_mode<std::string>(j, "oracle", c.modes, c.oracle,
                               [](const json& v) { return v.get<std::string>(); });
    read_per_mode<double>(j, "oracle_margin", c.modes, c.oracle_margin, [](const json& v) {
      if (!v.is_number()) throw std::invalid_argument("experiment config: oracle_margin must be a number");
      return v.get<double>();
    });
    c.actions = j.value("actions", c.actions);
    c.train = read_training(j, c.modes);
  } catch (const json::exception& e) {
    throw std::invalid_argument(std::string("experiment config: ") + e.what());
  } catch (const train::SettingError& e) {
    throw std::invalid_argument(std::string("experiment config: ") + e.what());
  }
  if (j.contains("env")) {
    // The per-mode key is the one a preset's oracles use (env_for): one inside env would be overridden.
    if (j.at("env").is_object() && j.at("env").contains("oracle_margin"))
      throw std::invalid_argument("experiment config: oracle_margin goes at the preset's top level (per mode), not in env");
    c.env = EnvConfig::from_json(j.at("env"));
  }
  c.validate();
  return c;
}

ExperimentConfig ExperimentConfig::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read experiment config " + path);
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {
    throw std::runtime_error(path + ": not valid JSON: " + e.what());
  }
  try {
    return from_json(j);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

}  // namespace raygate::eval
