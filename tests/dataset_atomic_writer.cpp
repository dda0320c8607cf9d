// The writer that tests/dataset_atomic_test.cpp spawns and kills: a program of its own, so
// CTest never runs it as a test. `dataset_atomic_writer write PATH` writes 40 episodes
// slowly (the parent kills it somewhere), saying on stdout when it starts to commit;
// `dataset_atomic_writer limited PATH` writes under a file size limit, as on a full disk,
// and must fail cleanly. Lines for the parent start with "@@ ".
#include <hdf5.h>
#include <signal.h>
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>

#include "tests/dataset_fixture.hpp"

namespace raygate::dataset {
namespace {

int write_slowly(const std::string& path) {
  const auto c = testing::make_content(40, 77, 84, 150, 10);
  ShardWriter w(path, c.meta, 1);
  for (size_t e = 0; e < c.episodes.size(); ++e) {
    w.add_episode(c.episodes[e], c.steps[e], c.frames[e].data());
    std::this_thread::sleep_for(std::chrono::milliseconds(3));
  }
  std::fputs("@@ committing\n", stdout);
  std::fflush(stdout);
  w.commit();
  std::fputs("@@ committed\n", stdout);
  std::fflush(stdout);
  return 0;
}

// Exit 3: failed with a DatasetError and left nothing; 4: left a temporary or a shard;
// 5: it fitted after all.
int write_limited(const std::string& path) {
  ::signal(SIGXFSZ, SIG_IGN);  // get EFBIG instead of being killed
  const rlimit limit{200000, 200000};
  ::setrlimit(RLIMIT_FSIZE, &limit);
  const auto c = testing::make_content(20, 78, 84, 150, 10);
  std::string temp;
  try {
    ShardWriter w(path, c.meta, 1);
    temp = w.temp_path();
    for (size_t e = 0; e < c.episodes.size(); ++e) w.add_episode(c.episodes[e], c.steps[e], c.frames[e].data());
    w.commit();
  } catch (const DatasetError& e) {
    std::printf("@@ %s\n", e.what());
    std::fflush(stdout);
    return std::filesystem::exists(temp) || std::filesystem::exists(path) ? 4 : 3;
  }
  return 5;
}

}  // namespace
}  // namespace raygate::dataset

int main(int argc, char** argv) {
  // As in raygate's main: after a failed write HDF5 1.10's atexit teardown closes the file's
  // leftover id again and crashes, so no teardown (the writer closes its files itself).
  H5dont_atexit();
  const std::string mode = argc == 3 ? argv[1] : "";
  if (mode == "write") return raygate::dataset::write_slowly(argv[2]);
  if (mode == "limited") return raygate::dataset::write_limited(argv[2]);
  std::fprintf(stderr, "usage: dataset_atomic_writer write|limited PATH\n");
  return 2;
}
