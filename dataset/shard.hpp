#pragma once
// A shard: one HDF5 file of a dataset folder. Written under a temporary name and renamed
// only when complete and checked, so a crash never leaves a shard that looks whole.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dataset/records.hpp"

namespace raygate::dataset {

// A clear, one-line error about a dataset file (names the file and the problem).
class DatasetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class ShardWriter {
 public:
  // Creates `<final_path>.tmp-<pid>` (final_path ends in .h5). `threads` compress chunks.
  ShardWriter(const std::string& final_path, const ShardMeta& meta, int threads = 1);
  ~ShardWriter();  // not committed: the temporary file is removed
  ShardWriter(const ShardWriter&) = delete;
  ShardWriter& operator=(const ShardWriter&) = delete;

  // Appends one episode: its steps (episode field is overwritten with the row index) and
  // their frames, steps.size() * height * width * 3 bytes, RGB HWC.
  void add_episode(const EpisodeRecord& episode, const std::vector<StepRecord>& steps,
                   const uint8_t* frames);
  // Writes checksums, closes, re-opens and verifies, then renames to final_path.
  void commit();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class ShardReader {
 public:
  // Opens and validates the schema (not the checksums: see verify_shard). Throws
  // DatasetError naming the file and the problem.
  explicit ShardReader(const std::string& path);
  ~ShardReader();
  ShardReader(ShardReader&&) noexcept;

  const std::string& path() const;
  const ShardMeta& meta() const;
  const std::vector<EpisodeRecord>& episodes() const;
  const std::vector<StepRecord>& steps() const;
  size_t num_steps() const;
  // Copies the frame of step `index` into out (height * width * 3 bytes).
  void read_frame(size_t index, uint8_t* out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The shard files (*.h5, not temporaries) of a dataset folder in name order, or the file
// itself. Throws DatasetError when there is none.
std::vector<std::string> list_shards(const std::string& dir_or_file);

}  // namespace raygate::dataset
