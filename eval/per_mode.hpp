#pragma once
// A preset key that takes one value for every mode, or its own value per mode:
//   "oracle": "direct"   or   "oracle": {"easy": "direct", "medium": "direct", "hard": "scan"}
#include <map>
#include <string>
#include <utility>

namespace raygate::eval {

template <typename T>
struct PerMode {
  T every{};                         // the value of each mode not named in by_mode
  std::map<std::string, T> by_mode;  // the modes with their own value

  PerMode() = default;
  PerMode(T value) : every(std::move(value)) {}  // NOLINT: one value for every mode reads as a plain T

  const T& for_mode(const std::string& mode) const {
    auto it = by_mode.find(mode);
    return it == by_mode.end() ? every : it->second;
  }
};

}  // namespace raygate::eval
