#pragma once
// Flags shared by the commands that build worlds (generate, eval, ...): --config FILE with
// an EnvConfig JSON, and --width/--height on top of it. Errors are one line naming the thing.
#include <cstdint>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "generator/config.hpp"

namespace raygate::app {

struct EnvFlags {
  std::string config_file;
  int width = 0, height = 0;  // 0: the config's
  // Set by add_env_flags: a flag given on the command line overrides the config, whatever
  // its value (so an explicit --width 0 is refused by validate(), not ignored).
  const CLI::Option *width_flag = nullptr, *height_flag = nullptr;
};

inline void add_env_flags(CLI::App& cmd, EnvFlags& f) {
  cmd.add_option("--config", f.config_file,
                 "EnvConfig JSON (keys of generator/config.hpp: turn_degrees, step_length, fov_degrees, ...); "
                 "missing keys keep their defaults");
  f.width_flag = cmd.add_option("--width", f.width, "frame width in pixels (default: the config's, 300)");
  f.height_flag = cmd.add_option("--height", f.height, "frame height in pixels (default: the config's, 168)");
}

inline EnvConfig env_config(const EnvFlags& f) {
  EnvConfig c;
  if (!f.config_file.empty()) {
    std::ifstream in(f.config_file);
    if (!in) throw std::runtime_error("cannot read config file " + f.config_file);
    std::stringstream text;
    text << in.rdbuf();
    try {
      c = EnvConfig::from_json(nlohmann::json::parse(text.str()));
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error("config file " + f.config_file + " is not valid JSON: " + e.what());
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error("config file " + f.config_file + ": " + e.what());
    }
  }
  if (f.width_flag ? f.width_flag->count() > 0 : f.width != 0) c.width = f.width;
  if (f.height_flag ? f.height_flag->count() > 0 : f.height != 0) c.height = f.height;
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  return c;
}

// A count flag that must be positive (CLI11 would accept 0 and negative numbers).
inline uint64_t positive_count(long long value, const std::string& flag) {
  if (value <= 0) throw std::runtime_error(flag + " must be a positive number, got " + std::to_string(value));
  return static_cast<uint64_t>(value);
}

inline uint64_t run_seed(long long value) {
  if (value < 0 || value >= (1LL << 32)) throw std::runtime_error("--seed must be in [0, 2^32), got " + std::to_string(value));
  return static_cast<uint64_t>(value);
}

inline int thread_count(int value) {
  if (value < 0) throw std::runtime_error("--threads must be >= 0 (0 = all cores), got " + std::to_string(value));
  return value;
}

}  // namespace raygate::app
