#pragma once
// A shard: one HDF5 file of a dataset folder. Written under a temporary name and renamed
// only when complete and checked, so a crash never leaves a shard that looks whole.
// Schema and guarantees: docs/dataset.md.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dataset/dataset_error.hpp"
#include "dataset/frame_codec.hpp"
#include "dataset/records.hpp"

namespace raygate::dataset {

class ShardWriter {
 public:
  // Creates `<final_path>.tmp-<pid>` (final_path ends in .h5 and must not exist: shards
  // are never overwritten). `threads` compress chunks in add_episode(raw frames).
  ShardWriter(const std::string& final_path, const ShardMeta& meta, int threads = 1);
  ~ShardWriter();  // not committed: the temporary file is removed
  ShardWriter(const ShardWriter&) = delete;
  ShardWriter& operator=(const ShardWriter&) = delete;

  // Appends one episode: its steps (episode field is overwritten with the row index; step
  // must count 0, 1, ...; steps.size() == episode.length) and their frames,
  // steps.size() * height * width * 3 bytes, RGB HWC. Throws DatasetError on bad records
  // or a failed write (the writer is then unusable; nothing is renamed).
  void add_episode(const EpisodeRecord& episode, const std::vector<StepRecord>& steps,
                   const uint8_t* frames);
  // The same with frames already compressed by compress_frame, e.g. in the threads that
  // rendered them (the fastest path: the frame is still in cache).
  void add_episode(const EpisodeRecord& episode, const std::vector<StepRecord>& steps,
                   std::vector<CompressedFrame> frames);
  // Writes the small arrays, the episode table and checksums, closes, fsyncs, re-opens and
  // verifies (schema, array checksums, every chunk's checksum), then renames to final_path
  // (never replacing a file) and fsyncs the folder. At least one step must have been added.
  void commit();

  size_t num_episodes() const;
  size_t num_steps() const;
  uint64_t frame_bytes_written() const;  // compressed frame bytes so far
  const std::string& final_path() const;
  const std::string& temp_path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class ShardReader {
 public:
  // Opens and validates the schema: version, every dataset present with the right type
  // and shape, counts consistent, values in range, array checksums (not the frame chunks:
  // see verify_shard; read_frame checks each chunk it reads). Throws DatasetError naming
  // the file and the problem.
  explicit ShardReader(const std::string& path);
  ~ShardReader();
  ShardReader(ShardReader&&) noexcept;
  ShardReader& operator=(ShardReader&&) noexcept;

  const std::string& path() const;
  const ShardMeta& meta() const;
  const std::vector<EpisodeRecord>& episodes() const;
  const std::vector<StepRecord>& steps() const;
  size_t num_steps() const;
  size_t frame_bytes() const;  // height * width * 3
  // CRC-32 of every frame's stored chunk (/checksums/frames), in step order.
  const std::vector<uint32_t>& frame_checksums() const;
  // Copies the frame of step `index` into out (height * width * 3 bytes). Decompresses
  // that one chunk only and checks its checksum. Thread-safe.
  void read_frame(size_t index, uint8_t* out) const;
  // Frames of several steps into out (indices.size() * frame_bytes(), in the given order),
  // decompressed on `threads` threads. For the trainer's minibatches.
  void read_frames(const std::vector<size_t>& indices, uint8_t* out, int threads = 1) const;
  // The stored bytes of a frame's chunk, checked against /checksums/frames. Thread-safe.
  CompressedFrame read_chunk(size_t index) const;
  // The chunks of frames first .. first+count-1 (for verify and merge), each checked
  // against its checksum; throws naming the first bad one.
  std::vector<CompressedFrame> read_chunks(size_t first, size_t count) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The shard files (*.h5, never temporaries) of a dataset folder in name order, or the file
// itself. Throws DatasetError when there is none.
std::vector<std::string> list_shards(const std::string& dir_or_file);
// Temporaries of unfinished writers in a folder (`*.h5.tmp-<pid>`), in name order.
std::vector<std::string> list_temporaries(const std::string& dir);

}  // namespace raygate::dataset
