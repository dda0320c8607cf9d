#pragma once
// The one scratch-folder rule for every suite: a fresh folder under $TMPDIR (or /tmp) named
// raygate-<tag>-XXXXXX by mkdtemp, so suites and cases running side by side never share one.
// ScratchDir removes it with everything in it unless RAYGATE_KEEP_SCRATCH is set (then its
// path is printed, for a post-mortem); ScratchTest gives each test case its own.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace raygate {

// A new empty folder; the caller removes it.
inline std::filesystem::path make_scratch_folder(const std::string& tag) {
  const std::string tmpl = (std::filesystem::temp_directory_path() / ("raygate-" + tag + "-XXXXXX")).string();
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  if (!::mkdtemp(buf.data())) throw std::runtime_error("cannot create a scratch folder " + tmpl);
  return buf.data();
}

class ScratchDir {
 public:
  explicit ScratchDir(const std::string& tag = "test") : path_(make_scratch_folder(tag).string()) {}
  ~ScratchDir() {
    if (std::getenv("RAYGATE_KEEP_SCRATCH")) {
      std::printf("scratch kept: %s\n", path_.c_str());
      return;
    }
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// A fixture with a fresh folder per test case, tagged with the suite's prefix and the case.
class ScratchTest : public ::testing::Test {
 protected:
  explicit ScratchTest(std::string prefix) : prefix_(std::move(prefix)) {}
  void SetUp() override {
    std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::replace(name.begin(), name.end(), '/', '_');  // parameterised cases are "Name/0"
    scratch_.emplace(prefix_ + "-" + name);
    dir_ = scratch_->path();
  }
  void TearDown() override { scratch_.reset(); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  std::filesystem::path dir_;

 private:
  std::string prefix_;
  std::optional<ScratchDir> scratch_;
};

}  // namespace raygate
