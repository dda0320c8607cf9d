// The side-by-side grid runner of eval/table_jobs.hpp.
#include "eval/table_jobs.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <stdexcept>
#include <thread>

namespace raygate::eval {
namespace fs = std::filesystem;

namespace {

void say(bool on, const std::string& text) {
  if (on) std::fprintf(stderr, "table: %s\n", text.c_str());
}

// A cell's process and how far its log has been read.
struct CellProcess {
  pid_t pid = -1;
  std::string name;
  fs::path log;
  std::streamoff read = 0;
  std::string partial;  // the log's last line while it is unfinished
};

// Starts `executable args...` with stdout and stderr appended to `log`; the process gets
// SIGTERM when this one dies, so a killed table leaves no cell training unseen (the cell
// resumes on the next run).
pid_t launch(const std::string& executable, const std::vector<std::string>& args, const fs::path& log) {
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot write " + log.string() + ": " + std::strerror(errno));
  std::vector<std::string> words{executable};
  words.insert(words.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  const std::string exec_failed = "raygate table: cannot run " + executable + "\n";
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fd);
    throw std::runtime_error(std::string("cannot start a cell's process: ") + std::strerror(errno));
  }
  if (pid == 0) {  // only async-signal-safe calls until exec
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(1);
    const int null_in = ::open("/dev/null", O_RDONLY);
    if (null_in >= 0) ::dup2(null_in, 0);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    ::execv(argv[0], argv.data());
    ssize_t ignored = ::write(2, exec_failed.data(), exec_failed.size());
    (void)ignored;
    ::_exit(127);
  }
  ::close(fd);
  return pid;
}

// The log lines of a cell worth showing here: its own table lines, its round lines (the
// cell's label or run is in each) and errors; not the per-epoch and per-batch ones, nor what
// the cell's process says of the other cells (left out, or finished earlier).
bool worth_forwarding(const std::string& line) {
  const bool other_cell = line.find(kLeftOut) != std::string::npos || line.find(kFinishedEarlier) != std::string::npos;
  return (line.rfind("table: cell ", 0) == 0 && !other_cell) || line.rfind("dagger: ", 0) == 0 ||
         line.rfind("raygate: ", 0) == 0;
}

void forward_new_lines(CellProcess& p, bool progress) {
  std::ifstream in(p.log, std::ios::binary);
  if (!in) return;
  in.seekg(p.read);
  std::string chunk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  p.read += static_cast<std::streamoff>(chunk.size());
  p.partial += chunk;
  size_t begin = 0;
  for (size_t end; (end = p.partial.find('\n', begin)) != std::string::npos; begin = end + 1) {
    const std::string line = p.partial.substr(begin, end - begin);
    if (progress && worth_forwarding(line)) std::fprintf(stderr, "%s\n", line.c_str());
  }
  p.partial.erase(0, begin);
}

std::string describe_exit(int status) {
  if (WIFEXITED(status)) return "exit status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("killed by signal ") + strsignal(WTERMSIG(status));
  return "stopped";
}

}  // namespace

TableResult run_table_jobs(const TableJobsOptions& options) {
  if (options.jobs < 1) throw std::invalid_argument("--jobs must be at least 1, not " + std::to_string(options.jobs));
  const bool progress = options.run.progress;
  const auto start = std::chrono::steady_clock::now();
  const std::string executable =
      options.executable.empty() ? fs::read_symlink("/proc/self/exe").string() : options.executable;

  // The oracle's rows and the cells finished earlier first, without training.
  TableRunOptions listing = options.run;
  listing.finished_only = true;
  listing.progress = false;
  listing.write_files = false;
  const TableResult before = run_table(listing);
  std::set<std::string> finished;
  for (const CellResult& c : before.cells)
    finished.insert(cell_name(options.run.config, c.algo, c.model, c.mode, c.seed));
  std::vector<std::string> pending;
  for (const std::string& name : cell_names(options.run.config))
    if (options.run.may_train(name) && !finished.count(name)) pending.push_back(name);
  for (const OracleRow& row : before.oracle) say(progress, oracle_line(row));
  say(progress, std::to_string(finished.size()) + " cells finished earlier, " + std::to_string(pending.size()) +
                    " to run, " + std::to_string(options.jobs) + " at a time at " + std::to_string(options.run.threads) +
                    (options.run.threads == 1 ? " thread" : " threads") + " each");

  std::vector<CellProcess> running;
  std::vector<std::string> failures;
  size_t next = 0;
  while ((failures.empty() && next < pending.size()) || !running.empty()) {
    while (failures.empty() && next < pending.size() && running.size() < static_cast<size_t>(options.jobs)) {
      CellProcess p;
      p.name = pending[next++];
      const fs::path dir = fs::path(options.run.out_dir) / "cells" / p.name;
      fs::create_directories(dir);
      p.log = dir / "log.txt";
      p.read = fs::exists(p.log) ? static_cast<std::streamoff>(fs::file_size(p.log)) : 0;
      p.pid = launch(executable,
                     {"table", "--config", options.config_path, "--out", options.run.out_dir, "--threads",
                      std::to_string(options.run.threads), "--cell", p.name},
                     p.log);
      say(progress, p.name + ": started (process " + std::to_string(p.pid) + ", log " + p.log.string() + ")");
      running.push_back(std::move(p));
    }
    bool any_ended = false;
    for (size_t i = 0; i < running.size();) {
      CellProcess& p = running[i];
      int status = 0;
      const pid_t done = ::waitpid(p.pid, &status, WNOHANG);
      if (done < 0 && errno == EINTR) continue;
      forward_new_lines(p, progress);
      if (done == 0) {
        ++i;
        continue;
      }
      any_ended = true;
      if (done < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
        failures.push_back(p.name + " failed (" + (done < 0 ? std::string(std::strerror(errno)) : describe_exit(status)) +
                           "; its log: " + p.log.string() + ")");
      running.erase(running.begin() + static_cast<std::ptrdiff_t>(i));
    }
    if (!any_ended) std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }

  TableRunOptions table = options.run;
  table.finished_only = true;
  table.progress = false;
  table.write_files = false;
  TableResult t = run_table(table);
  t.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  write_table(options.run.out_dir, t);  // with this run's wall time, not the listing's
  if (!failures.empty()) {
    std::string what;
    for (const std::string& f : failures) what += (what.empty() ? "" : "; ") + f;
    throw std::runtime_error("cell " + what);
  }
  return t;
}

}  // namespace raygate::eval
