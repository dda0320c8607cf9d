#pragma once
// Shared by the reliability_* suites: the real `raygate` binary run as a child process
// (optionally under a file size limit, or killed with SIGKILL), file digests to prove that
// nothing written earlier changed, the one-line error rule, and the figures the suites
// report (appended as JSON lines to $RAYGATE_RELIABILITY_LOG for scripts/fault_report.sh).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/scratch_test.hpp"

namespace raygate::reliability {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The suites' scratch folders are the shared ones (tests/scratch_test.hpp).
using Scratch = ::raygate::ScratchDir;

inline std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

// How a child ended, with what it printed.
struct Outcome {
  int exit_code = -1;  // -1 when killed by a signal
  int signal = 0;      // the signal that ended it, 0 when it exited
  std::string out, err;
  double seconds = 0;
  std::string command;  // for messages

  bool exited(int code) const { return signal == 0 && exit_code == code; }
  std::string describe() const {
    std::string s = command + "\n  -> " +
                    (signal ? "killed by signal " + std::to_string(signal) : "exit " + std::to_string(exit_code));
    if (exit_code == -2) s += " (hung: killed after the timeout)";
    s += "\n  stderr: " + err + "\n  stdout: " + out.substr(0, 2000);
    return s;
  }
};

struct ChildLimits {
  uint64_t file_size = 0;  // RLIMIT_FSIZE in bytes (0: none); SIGXFSZ ignored, so writes fail with EFBIG
};

// A running `raygate` child: stdout and stderr go to files beside `log_stem`.
class Child {
 public:
  Child(const std::vector<std::string>& args, const std::string& log_stem, const ChildLimits& limits = {})
      : out_path_(log_stem + ".out"), err_path_(log_stem + ".err") {
    command_ = RAYGATE_BINARY;
    for (const auto& a : args) command_ += " " + a;
    // Everything exec needs is prepared before fork: only async-signal-safe calls after it.
    std::vector<std::string> argv_s{RAYGATE_BINARY};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int out_fd = ::open(out_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    const int err_fd = ::open(err_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (out_fd < 0 || err_fd < 0) throw std::runtime_error("cannot create the logs of " + log_stem);
    const rlimit fsize{rlim_t(limits.file_size), rlim_t(limits.file_size)};
    std::fflush(nullptr);
    start_ = Clock::now();
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(out_fd, 1);
      ::dup2(err_fd, 2);
      if (limits.file_size) {
        ::signal(SIGXFSZ, SIG_IGN);  // an ignored signal stays ignored across exec
        ::setrlimit(RLIMIT_FSIZE, &fsize);
      }
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(out_fd);
    ::close(err_fd);
    if (pid_ < 0) throw std::runtime_error("fork failed");
  }
  ~Child() {
    if (pid_ > 0 && !reaped_) {
      ::kill(pid_, SIGKILL);
      int status;
      ::waitpid(pid_, &status, 0);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  pid_t pid() const { return pid_; }
  double seconds() const { return seconds_since(start_); }

  // True once the child has ended (reaps it; wait() then returns at once).
  bool finished() {
    if (reaped_) return true;
    int status;
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) reap(status);
    return reaped_;
  }
  void kill9() {
    if (!finished()) ::kill(pid_, SIGKILL);
  }
  // Waits for the end; a child still running after `timeout` seconds (a hang) is killed
  // and its outcome says so.
  Outcome wait(double timeout = 300) {
    bool hung = false;
    while (!finished()) {
      if (seconds() > timeout && !hung) {
        ::kill(pid_, SIGKILL);
        hung = true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (hung) outcome_.exit_code = -2;
    Outcome o = outcome_;
    o.out = read_text(out_path_);
    o.err = read_text(err_path_);
    o.command = command_;
    return o;
  }

 private:
  void reap(int status) {
    reaped_ = true;
    outcome_.seconds = seconds_since(start_);
    if (WIFSIGNALED(status)) {
      outcome_.signal = WTERMSIG(status);
      outcome_.exit_code = -1;
    } else {
      outcome_.exit_code = WEXITSTATUS(status);
    }
  }
  std::string out_path_, err_path_, command_;
  pid_t pid_ = -1;
  bool reaped_ = false;
  Outcome outcome_;
  Clock::time_point start_;
};

// Runs `raygate args...` to the end.
inline Outcome run(const std::vector<std::string>& args, const std::string& log_stem, const ChildLimits& limits = {}) {
  Child c(args, log_stem, limits);
  return c.wait();
}

// Runs every command, `parallel` at a time (most of a short run is process start-up, so
// this saves wall time on 2 cores); outcomes in the order given. Logs: <log_stem>-<i>.
inline std::vector<Outcome> run_all(const std::vector<std::vector<std::string>>& commands, const std::string& log_stem,
                                    size_t parallel = 4) {
  std::vector<Outcome> out(commands.size());
  for (size_t first = 0; first < commands.size(); first += parallel) {
    std::vector<std::unique_ptr<Child>> running;
    for (size_t i = first; i < std::min(commands.size(), first + parallel); ++i)
      running.push_back(std::make_unique<Child>(commands[i], log_stem + "-" + std::to_string(i)));
    for (size_t k = 0; k < running.size(); ++k) out[first + k] = running[k]->wait();
  }
  return out;
}

// Sleeps in small steps until the child ends or `seconds` pass; true when it ended first.
inline bool sleep_unless_finished(Child& c, double seconds) {
  const auto until = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < until) {
    if (c.finished()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return c.finished();
}

// A file's size and 64-bit FNV-1a digest of its bytes.
struct Digest {
  uint64_t size = 0, hash = 0;
  bool operator==(const Digest& o) const { return size == o.size && hash == o.hash; }
  bool operator!=(const Digest& o) const { return !(*this == o); }
};

inline Digest digest(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  Digest d;
  d.hash = 1469598103934665603ull;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), std::streamsize(buf.size()));
    const std::streamsize n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i) {
      d.hash ^= uint8_t(buf[size_t(i)]);
      d.hash *= 1099511628211ull;
    }
    d.size += uint64_t(n);
  }
  return d;
}

// Digest of every regular file under `dir` whose name ends in `suffix`, by path.
inline std::map<std::string, Digest> digest_tree(const std::string& dir, const std::string& suffix = ".h5") {
  std::map<std::string, Digest> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string p = e.path().string();
    if (e.is_regular_file() && p.size() >= suffix.size() && p.compare(p.size() - suffix.size(), suffix.size(), suffix) == 0)
      out[p] = digest(p);
  }
  return out;
}

// Files under `dir` whose name ends in `suffix` (recursively), sorted.
inline std::vector<std::string> files_ending(const std::string& dir, const std::string& suffix) {
  std::vector<std::string> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string p = e.path().string();
    if (e.is_regular_file() && p.size() >= suffix.size() && p.compare(p.size() - suffix.size(), suffix.size(), suffix) == 0)
      out.push_back(p);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Files under `dir` whose name contains `part`, e.g. ".tmp-" for writers' temporaries.
inline std::vector<std::string> files_containing(const std::string& dir, const std::string& part) {
  std::vector<std::string> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename().string().find(part) != std::string::npos)
      out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

inline std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  std::string line;
  while (std::getline(s, line))
    if (!line.empty()) out.push_back(line);
  return out;
}

// The error rule for bad input: the child exited (no signal) with a non-zero code, stderr
// is exactly one line "raygate: error: ..." that contains every `names` item, and no HDF5
// error stack appeared anywhere. Returns "" when it holds, else what broke it.
inline std::string error_rule_broken(const Outcome& o, const std::vector<std::string>& names) {
  if (o.signal) return "crashed with signal " + std::to_string(o.signal);
  if (o.exit_code == 0) return "exited 0 (the bad input was accepted)";
  if (o.err.find("HDF5-DIAG") != std::string::npos || o.out.find("HDF5-DIAG") != std::string::npos)
    return "printed an HDF5 error stack";
  const auto lines = lines_of(o.err);
  if (lines.size() != 1) return "printed " + std::to_string(lines.size()) + " lines on stderr, not one";
  if (lines[0].rfind("raygate: error: ", 0) != 0) return "stderr line is not 'raygate: error: ...'";
  for (const auto& n : names)
    if (lines[0].find(n) == std::string::npos) return "the error does not name '" + n + "'";
  return "";
}

#define EXPECT_ONE_LINE_ERROR(outcome, ...)                                                         \
  do {                                                                                              \
    const ::raygate::reliability::Outcome& o_ = (outcome);                                          \
    const std::string broken_ = ::raygate::reliability::error_rule_broken(o_, {__VA_ARGS__});      \
    EXPECT_EQ(broken_, "") << o_.describe();                                                        \
  } while (0)

// One figure of the suite, appended to $RAYGATE_RELIABILITY_LOG (one JSON object a line)
// and printed: what was done (`kind`, e.g. "kill", "bad-input", "write-error"), how many,
// how many files were checked intact afterwards, and how many were lost or damaged.
inline void report_figure(const std::string& suite, const std::string& kind, const std::string& target,
                          uint64_t count, uint64_t files_checked, uint64_t lost, const nlohmann::json& extra = {}) {
  nlohmann::json j{{"suite", suite}, {"kind", kind},         {"target", target},
                   {"count", count}, {"files_checked", files_checked}, {"lost", lost}};
  if (!extra.is_null()) j["extra"] = extra;
  std::printf("[figure] %s\n", j.dump().c_str());
  if (const char* log = std::getenv("RAYGATE_RELIABILITY_LOG"); log && *log) {
    std::ofstream out(log, std::ios::app);
    out << j.dump() << "\n";
  }
}

}  // namespace raygate::reliability
