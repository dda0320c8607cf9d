#pragma once
// What a test needs from the machine (PyTorch, h5py, a tmpfs mount, a subcommand). Outside CI
// a missing one skips the test with the reason; under CI=true, where scripts/test.sh installs
// everything and runs as root, it fails, so a suite cannot pass there by skipping.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

namespace raygate {

inline bool under_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

// Whether /usr/bin/python3 can import these modules ("torch, h5py").
inline bool python_can_import(const std::string& modules) {
  return std::system(("/usr/bin/python3 -c 'import " + modules + "' >/dev/null 2>&1").c_str()) == 0;
}

}  // namespace raygate

// Returns from the calling test function: skipped (outside CI) or failed (CI=true) with `reason`.
#define RAYGATE_REQUIRE(condition, reason)                                        \
  do {                                                                            \
    if (!(condition)) {                                                           \
      if (::raygate::under_ci()) {                                                \
        GTEST_FAIL() << reason << " (required under CI=true)";                    \
      } else {                                                                    \
        GTEST_SKIP() << reason;                                                   \
      }                                                                           \
    }                                                                             \
  } while (0)
