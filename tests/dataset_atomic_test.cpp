// Atomicity: a writer killed with SIGKILL at any moment (while appending, while
// committing) leaves no *.h5 that is partial, and the shards written before are untouched.
// The writer runs in a child process (tests/dataset_atomic_writer.cpp). Also: a write error
// (file size limit, as a full disk) gives one clear line and removes the temporary.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <thread>

#include "dataset/verify.hpp"
#include "tests/dataset_fixture.hpp"

namespace raygate::dataset {
namespace {

using Clock = std::chrono::steady_clock;

struct Child {
  pid_t pid = -1;
  FILE* out = nullptr;  // its stdout
};

Child spawn(const std::string& mode, const std::string& path) {
  int fds[2];
  EXPECT_EQ(::pipe(fds), 0);
  std::fflush(nullptr);
  Child c;
  c.pid = ::fork();
  if (c.pid == 0) {
    ::dup2(fds[1], 1);
    ::close(fds[0]);
    ::close(fds[1]);
    ::execl(RAYGATE_ATOMIC_WRITER, "dataset_atomic_writer", mode.c_str(), path.c_str(), static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  ::close(fds[1]);
  c.out = ::fdopen(fds[0], "r");
  return c;
}

int reap(Child& c) {
  int status = 0;
  ::waitpid(c.pid, &status, 0);
  std::fclose(c.out);
  return status;
}

// The child's next line for us (marked "@@ "), or "".
std::string read_line(FILE* f) {
  for (;;) {
    std::string line;
    int ch;
    while ((ch = std::fgetc(f)) != EOF && ch != '\n') line += char(ch);
    if (line.rfind("@@ ", 0) == 0) return line.substr(3);
    if (ch == EOF) return "";
  }
}

TEST(Atomic, KilledWritersLeaveNoPartialShardAndEarlierShardsIntact) {
  testing::ScratchDir dir;
  // Earlier shards, whose bytes must never change.
  std::map<std::string, std::vector<uint8_t>> earlier;
  for (int k = 0; k < 2; ++k) {
    const std::string p = dir / ("earlier" + std::to_string(k) + ".h5");
    testing::write_shard(p, testing::make_content(3, 100 + k));
    earlier[p] = testing::file_bytes(p);
  }
  // One undisturbed run, to time the phases.
  Child c = spawn("write", dir / "whole.h5");
  const auto t0 = Clock::now();
  ASSERT_EQ(read_line(c.out), "committing");
  const double writing = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto t1 = Clock::now();
  ASSERT_EQ(read_line(c.out), "committed");
  const double committing = std::chrono::duration<double>(Clock::now() - t1).count();
  ASSERT_EQ(reap(c), 0);
  ASSERT_TRUE(verify_shard(dir / "whole.h5").ok);
  earlier[dir / "whole.h5"] = testing::file_bytes(dir / "whole.h5");

  int killed = 0, appeared = 0;
  auto check_folder = [&](const std::string& victim) {
    for (const auto& shard : list_shards(dir.path())) {
      if (earlier.count(shard)) {
        EXPECT_EQ(testing::file_bytes(shard), earlier[shard]) << shard << " changed";
      } else {
        EXPECT_EQ(shard, victim);
        const VerifyReport v = verify_shard(shard, {1, true});
        EXPECT_TRUE(v.ok) << shard << " looks complete but is not: " << v.problem;
        ++appeared;
        std::filesystem::remove(shard);
      }
    }
    for (const auto& t : list_temporaries(dir.path())) std::filesystem::remove(t);
  };
  // Kills spread over the appending phase ...
  for (int k = 0; k < 10; ++k) {
    const std::string victim = dir / ("victim" + std::to_string(k) + ".h5");
    Child v = spawn("write", victim);
    std::this_thread::sleep_for(std::chrono::duration<double>(writing * (k + 0.5) / 10));
    ::kill(v.pid, SIGKILL);
    killed += WIFSIGNALED(reap(v));
    check_folder(victim);
  }
  // ... and over the commit (write tables, close, fsync, verify, rename), the last ones
  // after it should have finished.
  for (int k = 0; k < 10; ++k) {
    const std::string victim = dir / ("commit" + std::to_string(k) + ".h5");
    Child v = spawn("write", victim);
    EXPECT_EQ(read_line(v.out), "committing");
    std::this_thread::sleep_for(std::chrono::duration<double>(committing * k / 7));
    ::kill(v.pid, SIGKILL);
    killed += WIFSIGNALED(reap(v));
    check_folder(victim);
  }
  std::printf("20 kills: %d killed mid-write, %d finished a verified shard first (commit took %.0f ms)\n", killed,
              appeared, committing * 1e3);
  EXPECT_GE(killed, 12);
  EXPECT_EQ(list_shards(dir.path()).size(), earlier.size());
}

TEST(Atomic, WriteErrorIsOneLineAndCleansUp) {
  testing::ScratchDir dir;
  const std::string before = dir / "earlier.h5";
  testing::write_shard(before, testing::make_content(2, 5));
  const auto bytes = testing::file_bytes(before);
  Child c = spawn("limited", dir / "big.h5");
  const std::string message = read_line(c.out);
  const int status = reap(c);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 3) << "temporary or shard left behind; message: " << message;
  std::printf("write error: %s\n", message.c_str());
  EXPECT_EQ(message.rfind(dir / "big.h5: ", 0), 0u) << message;
  EXPECT_NE(message.find("File too large"), std::string::npos) << message;
  EXPECT_EQ(list_shards(dir.path()), std::vector<std::string>{before});
  EXPECT_TRUE(list_temporaries(dir.path()).empty());
  EXPECT_EQ(testing::file_bytes(before), bytes);
}

}  // namespace
}  // namespace raygate::dataset
