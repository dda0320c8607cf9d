#pragma once
// Text for one-line errors. Every error reaches the user as the single line
// "raygate: error: <what>", so a value echoed from untrusted input (a JSON string, a
// checkpoint attribute, a file name) must not bring its own line breaks or control bytes.
#include <cstdio>
#include <string>

namespace raygate {

// `s` with every control byte (below 0x20, and 0x7f) written as an escape: \n, \r, \t or
// \xHH. Bytes from 0x80 up stay as they are (UTF-8 prints on one line).
inline std::string one_line(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (const unsigned char c : s) {
    if (c >= 0x20 && c != 0x7f) {
      out += char(c);
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c == '\t') {
      out += "\\t";
    } else {
      char hex[5];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
  }
  return out;
}

// A value from the input, in single quotes, on one line: "unknown loss " + quoted(name).
inline std::string quoted(const std::string& s) { return "'" + one_line(s) + "'"; }

}  // namespace raygate
