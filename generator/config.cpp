#include "generator/config.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "base/error_text.hpp"

namespace raygate {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("invalid config: " + what);
}

bool finite_positive(double v) { return std::isfinite(v) && v > 0; }

}  // namespace

void EnvConfig::validate() const {
  require(finite_positive(room_size), "room_size must be positive");
  require(finite_positive(agent_radius) && agent_radius < room_size / 4, "agent_radius must be in (0, room_size/4)");
  require(finite_positive(reach_radius), "reach_radius must be positive");
  require(std::isfinite(oracle_margin) && oracle_margin >= 0 && oracle_margin < room_size / 4,
          "oracle_margin must be in [0, room_size/4)");
  require(max_steps > 0 && max_steps <= 100000, "max_steps must be in [1, 100000]");
  require(finite_positive(turn_degrees) && turn_degrees <= 180, "turn_degrees must be in (0, 180]");
  require(finite_positive(step_length) && step_length < room_size, "step_length must be in (0, room_size)");
  require(std::isfinite(fov_degrees) && fov_degrees >= 10 && fov_degrees <= 170, "fov_degrees must be in [10, 170]");
  require(width >= 8 && width <= 4096, "width must be in [8, 4096]");
  require(height >= 8 && height <= 4096, "height must be in [8, 4096]");
  require(finite_positive(eye_height) && eye_height < wall_height, "eye_height must be in (0, wall_height)");
  require(finite_positive(wall_height), "wall_height must be positive");
}

nlohmann::json EnvConfig::to_json() const {
  nlohmann::json j = {{"room_size", room_size},     {"agent_radius", agent_radius}, {"reach_radius", reach_radius},
                      {"max_steps", max_steps},     {"turn_degrees", turn_degrees}, {"step_length", step_length},
                      {"fov_degrees", fov_degrees}, {"width", width},               {"height", height},
                      {"eye_height", eye_height},   {"wall_height", wall_height}};
  if (oracle_margin != EnvConfig{}.oracle_margin) j["oracle_margin"] = oracle_margin;
  return j;
}

EnvConfig EnvConfig::from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("invalid config: expected a JSON object");
  EnvConfig c;
  for (const auto& item : j.items()) {
    // Named references, not a structured binding: lambdas may not capture those before C++20 (clang refuses).
    const std::string& key = item.key();
    const nlohmann::json& value = item.value();
    auto number = [&](double& field) {
      if (!value.is_number()) throw std::invalid_argument("invalid config: " + key + " must be a number");
      field = value.get<double>();
    };
    auto integer = [&](int& field) {
      if (!value.is_number_integer()) throw std::invalid_argument("invalid config: " + key + " must be an integer");
      // get<int>() would wrap a large number silently (4294967376 -> 80).
      const bool fits = value.is_number_unsigned()
                            ? value.get<uint64_t>() <= uint64_t(std::numeric_limits<int>::max())
                            : value.get<int64_t>() >= std::numeric_limits<int>::min() &&
                                  value.get<int64_t>() <= std::numeric_limits<int>::max();
      if (!fits) throw std::invalid_argument("invalid config: " + key + " is out of range");
      field = int(value.get<int64_t>());
    };
    if (key == "room_size") number(c.room_size);
    else if (key == "agent_radius") number(c.agent_radius);
    else if (key == "reach_radius") number(c.reach_radius);
    else if (key == "oracle_margin") number(c.oracle_margin);
    else if (key == "max_steps") integer(c.max_steps);
    else if (key == "turn_degrees") number(c.turn_degrees);
    else if (key == "step_length") number(c.step_length);
    else if (key == "fov_degrees") number(c.fov_degrees);
    else if (key == "width") integer(c.width);
    else if (key == "height") integer(c.height);
    else if (key == "eye_height") number(c.eye_height);
    else if (key == "wall_height") number(c.wall_height);
    else throw std::invalid_argument("invalid config: unknown key " + quoted(key));
  }
  c.validate();
  return c;
}

}  // namespace raygate
