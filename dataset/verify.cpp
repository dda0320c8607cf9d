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
    // Chunks in blocks: read in few large reads and checksummed in order (the first bad
    // one is named), then decompressed in parallel.
    constexpr size_t kBlock = 512;
    for (size_t begin = 0; begin < n; begin += kBlock) {
      const auto chunks = reader.read_chunks(begin, std::min(kBlock, n - begin));
      if (!options.decode) continue;
      const long count = long(chunks.size());
      long first_bad = count;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 8)
      for (long k = 0; k < count; ++k) {
        thread_local std::vector<uint8_t> frame;
        frame.resize(fb);
        const auto& c = chunks[size_t(k)];
        if (!decompress_frame(c.bytes.data(), c.bytes.size(), c.raw, frame.data(), fb)) {
#pragma omp critical(raygate_verify)
          first_bad = std::min(first_bad, k);
        }
      }
      if (first_bad < count) {
        const size_t i = begin + size_t(first_bad);
        const StepRecord& s = reader.steps()[i];
        report.problem = path + ": frame " + std::to_string(i) + " (episode " + std::to_string(s.episode) + ", step " +
                         std::to_string(s.step) + "): the chunk does not decompress to a " +
                         std::to_string(reader.meta().width) + "x" + std::to_string(reader.meta().height) + " frame";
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
