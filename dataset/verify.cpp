#include "dataset/verify.hpp"

#include <algorithm>
#include <vector>

#include "dataset/shard.hpp"

namespace raygate::dataset {

VerifyReport verify_shard(const std::string& path, const VerifyOptions& options) {
  VerifyReport report;
  try {
    const ShardReader reader(path);  // schema, values and array checksums
    report.episodes = reader.episodes().size();
    report.steps = reader.num_steps();
    const size_t n = reader.num_steps(), fb = reader.frame_bytes();
    const int threads = std::max(1, options.threads);
    // Chunks in blocks, each checked in parallel; the lowest bad index is the one named.
    constexpr size_t kBlock = 256;
    for (size_t begin = 0; begin < n; begin += kBlock) {
      const long count = long(std::min(kBlock, n - begin));
      long first_bad = count;
      std::string problem;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 4)
      for (long k = 0; k < count; ++k) {
        try {
          if (options.decode) {
            thread_local std::vector<uint8_t> frame;
            frame.resize(fb);
            reader.read_frame(begin + size_t(k), frame.data());
          } else {
            reader.read_chunk(begin + size_t(k));
          }
        } catch (const std::exception& e) {
#pragma omp critical(raygate_verify)
          if (k < first_bad) {
            first_bad = k;
            problem = e.what();
          }
        }
      }
      if (first_bad < count) {
        report.problem = problem;
        return report;
      }
    }
    report.ok = true;
  } catch (const std::exception& e) {
    report.problem = e.what();
  }
  return report;
}

}  // namespace raygate::dataset
