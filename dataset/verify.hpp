#pragma once
// Checking a shard end to end: the schema (everything ShardReader checks on open), the
// checksums of every array, and every frame chunk's checksum; optionally every frame is
// also decompressed (which checks zlib's Adler-32 of the pixels and the frame size).
#include <cstddef>
#include <string>

namespace raygate::dataset {

struct VerifyOptions {
  int threads = 1;     // decompress and checksum chunks in parallel
  bool decode = true;  // also decompress every frame (slower; commit() skips it)
};

struct VerifyReport {
  bool ok = false;
  std::string problem;  // the first bad item, one line naming the file ("" when ok)
  size_t episodes = 0, steps = 0;
};

// Never throws for a bad file: the problem is in the report.
VerifyReport verify_shard(const std::string& path, const VerifyOptions& options = {});

}  // namespace raygate::dataset
