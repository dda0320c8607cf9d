#pragma once
// Reading a printed table in the table suites.
#include <string>

namespace raygate {

// A printed table from its model rows to the wall-time line (the command above it differs).
inline std::string table_body(const std::string& s) {
  const size_t from = s.find("| model |");
  return from == std::string::npos ? std::string() : s.substr(from, s.find("Wall time") - from);
}

// How often `part` occurs in `text`.
inline size_t count_of(const std::string& text, const std::string& part) {
  size_t n = 0;
  for (size_t p = 0; (p = text.find(part, p)) != std::string::npos; p += part.size()) ++n;
  return n;
}

}  // namespace raygate
