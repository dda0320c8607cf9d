// The one atomic replace below every file raygate writes (base/atomic_file.hpp): the new
// content whole after it, and after any failure the old file as it was, no temporary left
// behind and one line naming the file.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "base/atomic_file.hpp"
#include "tests/reliability_process.hpp"
#include "tests/scratch_test.hpp"

namespace raygate {
namespace {

namespace fs = std::filesystem;
using reliability::read_text;
using reliability::write_text;

class AtomicFileTest : public ScratchTest {
 protected:
  AtomicFileTest() : ScratchTest("atomic_file") {}
  // Names in the scratch folder other than `keep`.
  std::vector<std::string> others(const std::vector<std::string>& keep) const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) {
      const std::string name = e.path().filename().string();
      if (std::find(keep.begin(), keep.end(), name) == keep.end()) names.push_back(name);
    }
    return names;
  }
  std::string error_of(const std::function<void()>& f) {
    try {
      f();
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  }
};

TEST_F(AtomicFileTest, ReplacesTheWholeContent) {
  const std::string file = path("state.json");
  write_text(file, "old and longer than the new content\n");
  write_file_atomically(file, "new\n");
  EXPECT_EQ(read_text(file), "new\n");
  const std::string big(3 << 20, 'x');  // more than one stream buffer
  write_file_atomically(file, big);
  EXPECT_EQ(read_text(file), big);
  EXPECT_EQ(others({"state.json"}), std::vector<std::string>{});
}

// A rename replaces the name, never the old file's bytes: a hard link to the old file still
// reads the old content, which a write in place would have changed.
TEST_F(AtomicFileTest, ReplacesByRenameNotInPlace) {
  const std::string file = path("result.json"), link = path("link");
  write_text(file, "old");
  fs::create_hard_link(file, link);
  write_file_atomically(file, "new");
  EXPECT_EQ(read_text(file), "new");
  EXPECT_EQ(read_text(link), "old");
}

TEST_F(AtomicFileTest, AFailedWriteKeepsTheOldFileAndNoTemporary) {
  const std::string file = path("c.h5");
  write_text(file, "old");
  // The writer fails half way: its exception passes through unchanged.
  EXPECT_EQ(error_of([&] {
              replace_file(file, [](const std::string& temporary) {
                write_text(temporary, "half of the n");
                throw std::invalid_argument("disk on fire");
              });
            }),
            "disk on fire");
  EXPECT_EQ(read_text(file), "old");
  EXPECT_EQ(others({"c.h5"}), std::vector<std::string>{});
}

TEST_F(AtomicFileTest, AFailedRenameKeepsTheOldFileAndNoTemporary) {
  // A non-empty folder under the final name: the temporary is written and fsynced, the
  // rename fails.
  const std::string target = path("accuracy.json");
  fs::create_directories(fs::path(target) / "inside");
  const std::string message = error_of([&] { write_file_atomically(target, "{}"); });
  EXPECT_EQ(message.rfind("cannot write " + target + ": ", 0), 0u) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  EXPECT_TRUE(fs::is_directory(fs::path(target) / "inside"));
  EXPECT_EQ(others({"accuracy.json"}), std::vector<std::string>{});
}

TEST_F(AtomicFileTest, AMissingFolderIsOneLineNamingTheFile) {
  const std::string file = path("no/such/folder/curve.json");
  const std::string message = error_of([&] { write_file_atomically(file, "[]"); });
  EXPECT_EQ(message, "cannot write " + file + ": No such file or directory");
  EXPECT_EQ(others({}), std::vector<std::string>{});
}

TEST_F(AtomicFileTest, CopiesAtomicallyAndAMissingSourceKeepsTheTarget) {
  write_text(path("from"), "shard bytes");
  write_text(path("to"), "old");
  copy_file_atomically(path("from"), path("to"));
  EXPECT_EQ(read_text(path("to")), "shard bytes");
  EXPECT_NE(error_of([&] { copy_file_atomically(path("missing"), path("to")); }).find("cannot write " + path("to")),
            std::string::npos);
  EXPECT_EQ(read_text(path("to")), "shard bytes");
  EXPECT_EQ(others({"from", "to"}), std::vector<std::string>{});
}

TEST_F(AtomicFileTest, TheSuffixKeepsTheEndingWritersChooseTheFormatBy) {
  std::string seen;
  replace_file(
      path("episodes.mp4"), [&](const std::string& temporary) { write_text(seen = temporary, "video"); }, ".mp4");
  EXPECT_EQ(seen, temporary_path(path("episodes.mp4")) + ".mp4");
  EXPECT_EQ(read_text(path("episodes.mp4")), "video");
  EXPECT_EQ(others({"episodes.mp4"}), std::vector<std::string>{});
}

TEST_F(AtomicFileTest, MovingWithoutOverwriteNeverReplaces) {
  write_text(path("a.h5"), "earlier shard");
  write_text(path("a.h5.tmp"), "new shard");
  try {
    move_into_place(path("a.h5.tmp"), path("a.h5"), /*overwrite=*/false);
    ADD_FAILURE() << "replaced an existing shard";
  } catch (const std::system_error& e) {
    EXPECT_EQ(e.code(), std::errc::file_exists);
  }
  EXPECT_EQ(read_text(path("a.h5")), "earlier shard");
  move_into_place(path("a.h5.tmp"), path("b.h5"), /*overwrite=*/false);
  EXPECT_EQ(read_text(path("b.h5")), "new shard");
  EXPECT_FALSE(fs::exists(path("a.h5.tmp")));
}

}  // namespace
}  // namespace raygate
