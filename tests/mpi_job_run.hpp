#pragma once
// Shared by the mpi_* suites: a command run under mpirun (as root, oversubscribed where the
// ranks outnumber the cores), its exit code and stderr, and a time limit so that a hang
// fails the test instead of stalling CTest.
#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

namespace raygate {

struct Finished {
  int exit_code = -1;
  std::string err;
};

inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline Finished run(const std::string& command, const std::string& err_file, int timeout_s = 120) {
  const std::string line = "timeout -s KILL " + std::to_string(timeout_s) + " " + command + " > /dev/null 2> " +
                           err_file;
  const int status = std::system(line.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, read_text(err_file)};
}

// Open MPI refuses root without these; --oversubscribe lets 3 ranks share 2 cores.
inline std::string mpirun(int ranks) {
  return "env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 "
         "mpirun -np " + std::to_string(ranks) + " ";
}

// Starts `command` in the background (stderr to err_file); returns mpirun's pid, 0 on failure.
inline int start_in_background(const std::string& command, const std::string& err_file) {
  const std::string pid_file = err_file + ".pid";
  if (std::system(("(" + command + " > /dev/null 2> " + err_file + " & echo $! > " + pid_file + "; wait) &").c_str()) != 0)
    return 0;
  int pid = 0;
  for (int i = 0; i < 100 && pid == 0; ++i) {  // the echo runs in the background too
    std::ifstream in(pid_file);
    if (!(in >> pid)) pid = 0;
    if (pid == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pid;
}

// The newest `name` process that mpirun `mpirun_pid` started (its ranks are its children);
// 0 when there is none.
inline int newest_rank(int mpirun_pid, const std::string& name) {
  int pid = 0;
  if (FILE* p = ::popen(("pgrep -n -P " + std::to_string(mpirun_pid) + " " + name).c_str(), "r")) {
    if (std::fscanf(p, "%d", &pid) != 1) pid = 0;
    ::pclose(p);
  }
  return pid;
}

// Seconds until `pid` is gone, or a negative number if it still runs after `limit_s`.
inline double seconds_until_gone(int pid, int limit_s) {
  const auto t0 = std::chrono::steady_clock::now();
  while (::kill(pid, 0) == 0) {
    if (std::chrono::steady_clock::now() - t0 > std::chrono::seconds(limit_s)) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace raygate
