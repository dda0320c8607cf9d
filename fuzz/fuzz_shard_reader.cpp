// libFuzzer: a shard file made of fuzzed bytes, opened the way every command opens one.
// The contract: ShardReader and reading frames throw DatasetError (one line) or succeed;
// verify_shard never throws. Any other exception, a crash, a sanitizer report, a hang or
// a huge allocation (a corrupt header asking for gigabytes) is a finding.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "dataset/shard.hpp"
#include "dataset/verify.hpp"

namespace {

// One file per process, rewritten for every input (HDF5 opens files by name).
const std::string& scratch_path() {
  static const std::string path = [] {
    const char* dir = std::getenv("RAYGATE_FUZZ_TMP");
    return std::string(dir && *dir ? dir : "/tmp") + "/raygate-fuzz-shard-" + std::to_string(getpid()) + ".h5";
  }();
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string& path = scratch_path();
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);

  (void)raygate::dataset::verify_shard(path, {1, true});
  try {
    const raygate::dataset::ShardReader reader(path);
    std::vector<uint8_t> frame(reader.frame_bytes());
    const size_t n = std::min<size_t>(reader.num_steps(), 64);
    for (size_t i = 0; i < n; ++i) reader.read_frame(i, frame.data());
    (void)raygate::dataset::list_shards(path);
  } catch (const raygate::dataset::DatasetError&) {
  }
  return 0;
}
