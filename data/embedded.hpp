#pragma once
// The files of data/ (objects, instructions, vocabulary), compiled into the binary.
#include <string_view>

namespace raygate::data {
// Contents of data/<name>; throws std::runtime_error for an unknown name.
std::string_view embedded_file(std::string_view name);
}  // namespace raygate::data
