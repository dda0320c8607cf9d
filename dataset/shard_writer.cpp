// ShardWriter: frames go to the file as they come (direct chunk writes of frames we
// compressed ourselves); the small per-step arrays and the episode table are kept in
// memory and written at commit, with the checksums.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <system_error>
#include <thread>

#include <nlohmann/json.hpp>

#include "base/atomic_file.hpp"
#include "dataset/hdf5_io.hpp"
#include "dataset/schema.hpp"
#include "dataset/shard.hpp"
#include "dataset/verify.hpp"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "checksums are taken over little-endian arrays");

namespace raygate::dataset {
namespace {

bool exists(const std::string& path) {
  struct stat st;
  return ::lstat(path.c_str(), &st) == 0;
}

std::string parent_dir(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

uint32_t crc_of(const void* data, size_t bytes) { return crc32(static_cast<const uint8_t*>(data), bytes); }

}  // namespace

struct ShardWriter::Impl {
  std::string final_path, temp_path;
  ShardMeta meta;
  int threads = 1;
  size_t frame_bytes = 0;
  h5::Where where;  // errors name the final path: the name the user gave
  h5::Id file, frames;
  // Per-step arrays and the episode table, written at commit.
  std::vector<uint8_t> oracle_action, action, actor;
  std::vector<uint32_t> episode;
  std::vector<uint16_t> step;
  std::vector<uint32_t> frame_crc;
  std::vector<EpisodeRecord> episodes;
  uint64_t frame_bytes_written = 0;
  // Writeback is started every kWritebackBytes, so the fsync at commit has little left.
  static constexpr uint64_t kWritebackBytes = uint64_t(32) << 20;
  int writeback_fd = -1;
  uint64_t writeback_mark = 0;
  bool committed = false, broken = false;

  void create();
  void append(const EpisodeRecord& e, const std::vector<StepRecord>& steps, std::vector<CompressedFrame> chunks);
  void write_tables();
  void start_writeback() {
    if (writeback_fd < 0 || frame_bytes_written - writeback_mark < kWritebackBytes) return;
    ::sync_file_range(writeback_fd, 0, 0, SYNC_FILE_RANGE_WRITE);  // asynchronous; a hint only
    writeback_mark = frame_bytes_written;
  }
  void discard() noexcept {
    frames.close();
    file.close();
    if (writeback_fd >= 0) ::close(writeback_fd);
    writeback_fd = -1;
    if (!committed && !temp_path.empty()) ::unlink(temp_path.c_str());
  }
};

void ShardWriter::Impl::create() {
  const h5::Where& w = where;
  h5::Id fapl = w.check(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "cannot create file properties");
  // The 1.10 format: checksummed superblock, object headers and chunk indexes, so damaged
  // metadata is detected on read (HDF5 >= 1.10 reads it; h5py does).
  w.check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V110, H5F_LIBVER_V110), "cannot set the file format");
  w.check(H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_STRONG), "cannot set the close degree");
  h5::Id fcpl = w.check(H5Pcreate(H5P_FILE_CREATE), H5Pclose, "cannot create file properties");
  w.check(H5Pset_obj_track_times(fcpl.get(), false), "cannot turn off timestamps");
  w.check(H5Pset_link_phase_change(fcpl.get(), 64, 48), "cannot set link storage");
  w.check(H5Pset_attr_phase_change(fcpl.get(), 32, 24), "cannot set attribute storage");
  file = w.check(H5Fcreate(temp_path.c_str(), H5F_ACC_EXCL, fcpl.get(), fapl.get()), H5Fclose,
                 "cannot create " + temp_path);
  writeback_fd = ::open(temp_path.c_str(), O_RDONLY | O_CLOEXEC);

  // /frames: one frame per chunk, deflate in the pipeline (we write the deflated bytes).
  const hsize_t H = hsize_t(meta.height), W = hsize_t(meta.width);
  const hsize_t dims[4] = {0, H, W, 3}, maxdims[4] = {H5S_UNLIMITED, H, W, 3}, chunk[4] = {1, H, W, 3};
  h5::Id space = w.check(H5Screate_simple(4, dims, maxdims), H5Sclose, "cannot create the dataspace of /frames");
  h5::Id dcpl = w.check(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "cannot create dataset properties");
  w.check(H5Pset_obj_track_times(dcpl.get(), false), "cannot turn off timestamps");
  w.check(H5Pset_chunk(dcpl.get(), 4, chunk), "cannot set chunking");
  w.check(H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER), "cannot set fill time");
  w.check(H5Pset_deflate(dcpl.get(), 1), "cannot set the deflate filter");
  h5::Id dapl = w.check(H5Pcreate(H5P_DATASET_ACCESS), H5Pclose, "cannot create dataset properties");
  w.check(H5Pset_chunk_cache(dapl.get(), 0, 0, 1.0), "cannot set the chunk cache");  // direct writes
  frames = w.check(H5Dcreate2(file.get(), schema::kFrames, H5T_STD_U8LE, space.get(), H5P_DEFAULT, dcpl.get(),
                              dapl.get()),
                   H5Dclose, "cannot create /frames");
}

void ShardWriter::Impl::append(const EpisodeRecord& e, const std::vector<StepRecord>& steps,
                               std::vector<CompressedFrame> chunks) {
  const h5::Where& w = where;
  if (committed) w.fail("cannot add an episode: the shard is already committed");
  if (broken) w.fail("cannot add an episode after a failed write");
  const std::string row = "episode " + std::to_string(episodes.size()) + ": ";
  const std::string problem = schema::episode_problem(e, steps, 0, steps.size(), meta.vocabulary.size());
  if (!problem.empty()) w.fail(row + problem);
  if (chunks.size() != steps.size())
    w.fail(row + std::to_string(steps.size()) + " steps but " + std::to_string(chunks.size()) + " frames");
  for (size_t k = 0; k < chunks.size(); ++k) {
    const auto& c = chunks[k];
    if (c.raw ? c.bytes.size() != frame_bytes : c.bytes.empty() || c.bytes.size() > frame_bytes + 64)
      w.fail(row + "frame " + std::to_string(k) + " has " + std::to_string(c.bytes.size()) +
             " bytes, not a frame of " + std::to_string(meta.height) + "x" + std::to_string(meta.width));
  }
  broken = true;  // until the whole episode is in
  const hsize_t first = step.size();
  const hsize_t dims[4] = {first + chunks.size(), hsize_t(meta.height), hsize_t(meta.width), 3};
  w.check(H5Dset_extent(frames.get(), dims), "cannot extend /frames");
  for (size_t k = 0; k < chunks.size(); ++k) {
    const hsize_t offset[4] = {first + k, 0, 0, 0};
    const auto& c = chunks[k];
    w.check(H5Dwrite_chunk(frames.get(), H5P_DEFAULT, c.raw ? 1u : 0u, offset, c.bytes.size(), c.bytes.data()),
            "cannot write frame " + std::to_string(first + k));
    frame_crc.push_back(c.crc32);
    frame_bytes_written += c.bytes.size();
  }
  const uint32_t index = uint32_t(episodes.size());
  for (const StepRecord& s : steps) {
    oracle_action.push_back(s.oracle_action);
    action.push_back(s.action);
    actor.push_back(s.actor);
    episode.push_back(index);
    step.push_back(s.step);
  }
  episodes.push_back(e);
  episodes.back().first_step = first;
  broken = false;
  start_writeback();
}

void ShardWriter::Impl::write_tables() {
  const h5::Where& w = where;
  const hid_t root = file.get();
  const hsize_t N = step.size(), E = episodes.size();
  nlohmann::json sums = nlohmann::json::object();  // dataset path -> CRC-32 of its values

  h5::write_array(root, schema::kOracleAction, h5::Dtype::U8, {N}, oracle_action.data(), w);
  sums[schema::kOracleAction] = crc_of(oracle_action.data(), N);
  h5::write_array(root, schema::kAction, h5::Dtype::U8, {N}, action.data(), w);
  sums[schema::kAction] = crc_of(action.data(), N);
  h5::write_array(root, schema::kActor, h5::Dtype::U8, {N}, actor.data(), w);
  sums[schema::kActor] = crc_of(actor.data(), N);
  h5::write_array(root, schema::kEpisode, h5::Dtype::U32, {N}, episode.data(), w);
  sums[schema::kEpisode] = crc_of(episode.data(), N * 4);
  h5::write_array(root, schema::kStep, h5::Dtype::U16, {N}, step.data(), w);
  sums[schema::kStep] = crc_of(step.data(), N * 2);

  h5::Id gcpl = h5::group_creation(w);
  h5::Id checks = w.check(H5Gcreate2(root, "checksums", H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), H5Gclose,
                          "cannot create group /checksums");
  h5::write_array(checks.get(), "frames", h5::Dtype::U32, {N}, frame_crc.data(), w);
  sums[schema::kFrameChecksums] = crc_of(frame_crc.data(), N * 4);
  checks.close();

  h5::Id group = w.check(H5Gcreate2(root, schema::kEpisodes, H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), H5Gclose,
                         "cannot create group /episodes");
  const hid_t g = group.get();
  auto column = [&](const char* name, h5::Dtype type, std::vector<hsize_t> dims, const auto& values) {
    h5::write_array(g, name, type, dims, values.data(), w);
    sums[std::string(schema::kEpisodes) + "/" + name] = crc_of(values.data(), values.size() * sizeof(values[0]));
  };
  auto strings = [&](const char* name, auto get) {
    std::vector<std::string> values;
    for (const auto& e : episodes) values.push_back(get(e));
    const auto bytes = h5::write_strings(g, name, values, w);
    sums[std::string(schema::kEpisodes) + "/" + name] = crc_of(bytes.data(), bytes.size());
  };
  auto numbers = [&](auto get) {
    std::vector<std::decay_t<decltype(get(episodes[0]))>> v;
    for (const auto& e : episodes) v.push_back(get(e));
    return v;
  };
  size_t L = 1;
  for (const auto& e : episodes) L = std::max(L, e.tokens.size());
  std::vector<int32_t> tokens(E * L, -1), object_id, target;
  std::vector<float> object_xy, start;
  for (size_t i = 0; i < E; ++i) {
    const auto& e = episodes[i];
    std::copy(e.tokens.begin(), e.tokens.end(), tokens.begin() + i * L);
    for (const auto& o : e.objects) {
      object_id.push_back(o.object_id);
      object_xy.push_back(o.x);
      object_xy.push_back(o.y);
    }
    start.insert(start.end(), {e.agent_x, e.agent_y, e.agent_heading});
  }
  const hsize_t K = kObjectsPerEpisode;
  column("seed", h5::Dtype::U64, {E}, numbers([](const EpisodeRecord& e) { return e.seed; }));
  strings("mode", [](const EpisodeRecord& e) { return e.mode; });
  strings("split", [](const EpisodeRecord& e) { return e.split; });
  column("instruction_id", h5::Dtype::I32, {E}, numbers([](const EpisodeRecord& e) { return e.instruction_id; }));
  strings("instruction", [](const EpisodeRecord& e) { return e.instruction; });
  column("tokens", h5::Dtype::I32, {E, L}, tokens);
  column("target_object", h5::Dtype::I32, {E}, numbers([](const EpisodeRecord& e) { return e.target_object; }));
  column("target_slot", h5::Dtype::I32, {E}, numbers([](const EpisodeRecord& e) { return e.target_slot; }));
  column("object_id", h5::Dtype::I32, {E, K}, object_id);
  column("object_xy", h5::Dtype::F32, {E, K, 2}, object_xy);
  column("agent_start", h5::Dtype::F32, {E, 3}, start);
  strings("outcome", [](const EpisodeRecord& e) { return e.outcome; });
  column("length", h5::Dtype::I32, {E}, numbers([](const EpisodeRecord& e) { return e.length; }));
  column("round", h5::Dtype::I32, {E}, numbers([](const EpisodeRecord& e) { return e.round; }));
  column("beta", h5::Dtype::F32, {E}, numbers([](const EpisodeRecord& e) { return e.beta; }));
  column("first_step", h5::Dtype::U64, {E}, numbers([](const EpisodeRecord& e) { return e.first_step; }));
  group.close();

  h5::write_attribute(root, "format", schema::kFormat, w);
  h5::write_attribute(root, "schema_version", kSchemaVersion, h5::Dtype::I32, w);
  h5::write_attribute(root, "tool_version", meta.tool_version, w);
  h5::write_attribute(root, "config", meta.config_json, w);
  h5::write_attribute(root, "height", meta.height, h5::Dtype::I32, w);
  h5::write_attribute(root, "width", meta.width, h5::Dtype::I32, w);
  h5::write_attribute(root, "num_steps", int64_t(N), h5::Dtype::U64, w);
  h5::write_attribute(root, "num_episodes", int64_t(E), h5::Dtype::U64, w);
  if (!meta.vocabulary.empty()) h5::write_attribute(root, "vocabulary", nlohmann::json(meta.vocabulary).dump(), w);
  nlohmann::json checksums{{"algorithm", "crc32"}, {"datasets", sums}};
  h5::write_attribute(root, "checksums", checksums.dump(), w);
}

ShardWriter::ShardWriter(const std::string& final_path, const ShardMeta& meta, int threads)
    : impl_(std::make_unique<Impl>()) {
  h5::quiet();
  Impl& m = *impl_;
  m.final_path = final_path;
  m.meta = meta;
  m.threads = std::max(1, threads);
  m.where.file = final_path;
  const h5::Where& w = m.where;
  if (final_path.size() < 4 || final_path.compare(final_path.size() - 3, 3, ".h5") != 0)
    w.fail("a shard's name must end in .h5");
  if (meta.height < 1 || meta.width < 1 || meta.height > schema::kMaxImageSide || meta.width > schema::kMaxImageSide)
    w.fail("frame size " + std::to_string(meta.width) + "x" + std::to_string(meta.height) + " is not valid");
  for (const auto& word : meta.vocabulary)
    if (word.empty()) w.fail("the vocabulary has an empty word");
  m.frame_bytes = size_t(meta.height) * meta.width * 3;
  struct stat st;
  const std::string dir = parent_dir(final_path);
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) w.fail("folder " + dir + " does not exist");
  if (exists(final_path)) w.fail("already exists (shards are never overwritten)");
  m.temp_path = temporary_path(final_path);
  ::unlink(m.temp_path.c_str());  // a dead writer of an earlier process with our pid
  try {
    m.create();
  } catch (...) {
    m.discard();
    throw;
  }
}

ShardWriter::~ShardWriter() {
  h5::quiet();
  impl_->discard();
}

void ShardWriter::add_episode(const EpisodeRecord& episode, const std::vector<StepRecord>& steps,
                              const uint8_t* frames) {
  h5::quiet();
  Impl& m = *impl_;
  std::vector<CompressedFrame> chunks(steps.size());
  const long n = long(steps.size());
#pragma omp parallel for num_threads(m.threads) schedule(dynamic, 1)
  for (long k = 0; k < n; ++k) chunks[k] = compress_frame(frames + size_t(k) * m.frame_bytes, m.meta.height, m.meta.width);
  m.append(episode, steps, std::move(chunks));
}

void ShardWriter::add_episode(const EpisodeRecord& episode, const std::vector<StepRecord>& steps,
                              std::vector<CompressedFrame> frames) {
  h5::quiet();
  impl_->append(episode, steps, std::move(frames));
}

void ShardWriter::commit() {
  h5::quiet();
  Impl& m = *impl_;
  const h5::Where& w = m.where;
  if (m.committed) w.fail("already committed");
  if (m.broken) w.fail("cannot commit after a failed write");
  if (m.step.empty()) w.fail("cannot commit a shard without any recorded step");
  m.broken = true;
  m.write_tables();
  w.check(m.frames.close(), "cannot close /frames");
  w.check(m.file.close(), "cannot close the file (disk full?)");
  // The flush to disk and the read-back check (from the page cache) overlap; both must pass
  // before the rename.
  std::string sync_error;
  std::thread flush([&] {
    try {
      fsync_file(m.temp_path);
    } catch (const std::system_error& e) {
      sync_error = e.code().message();
    }
  });
  VerifyReport report;
  try {
    report = verify_shard(m.temp_path, {m.threads, false});
  } catch (...) {
    flush.join();
    throw;
  }
  flush.join();
  if (!sync_error.empty()) w.fail("cannot fsync " + m.temp_path + ": " + sync_error);
  if (!report.ok) w.fail("the written file does not verify: " + report.problem);
  try {
    move_into_place(m.temp_path, m.final_path, /*overwrite=*/false);
  } catch (const std::system_error& e) {
    w.fail(e.code() == std::errc::file_exists ? "appeared while writing (shards are never overwritten)"
                                              : "cannot rename the temporary file: " + e.code().message());
  }
  m.committed = true;
}

size_t ShardWriter::num_episodes() const { return impl_->episodes.size(); }
size_t ShardWriter::num_steps() const { return impl_->step.size(); }
uint64_t ShardWriter::frame_bytes_written() const { return impl_->frame_bytes_written; }
const std::string& ShardWriter::final_path() const { return impl_->final_path; }
const std::string& ShardWriter::temp_path() const { return impl_->temp_path; }

}  // namespace raygate::dataset
