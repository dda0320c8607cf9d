// ShardReader: checks everything small on open (schema, values, array checksums) and
// streams frames one chunk at a time.
#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <mutex>

#include <nlohmann/json.hpp>

#include "dataset/hdf5_io.hpp"
#include "dataset/schema.hpp"
#include "dataset/shard.hpp"

namespace raygate::dataset {
namespace {

// Serialises our HDF5 calls from reader threads (HDF5 builds without thread safety exist).
std::mutex& hdf5_mutex() {
  static std::mutex m;
  return m;
}

std::string hex(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%08x", v);
  return buf;
}

constexpr int64_t kMaxRows = int64_t(1) << 32;

}  // namespace

struct ShardReader::Impl {
  std::string path;
  h5::Where where;
  ShardMeta meta;
  std::vector<EpisodeRecord> episodes;
  std::vector<StepRecord> steps;
  std::vector<uint32_t> frame_crc;
  size_t frame_bytes = 0;
  h5::Id file, frames;
  nlohmann::json sums;  // dataset path -> CRC-32

  void open();
  void check_sum(const std::string& path, const void* data, size_t bytes) const;
  template <typename T>
  std::vector<T> read(const std::string& path, const std::vector<int64_t>& dims, std::vector<hsize_t>* shape = nullptr);
  std::vector<std::string> read_strings(const std::string& path, size_t rows);
  void open_frames(int64_t N);
  // The stored bytes of frame `index`'s chunk, checked against its checksum.
  CompressedFrame read_stored(size_t index) const;
  std::string frame_name(size_t i) const {
    if (i >= steps.size()) return "frame " + std::to_string(i);
    return "frame " + std::to_string(i) + " (episode " + std::to_string(steps[i].episode) + ", step " +
           std::to_string(steps[i].step) + ")";
  }
};

void ShardReader::Impl::check_sum(const std::string& name, const void* data, size_t bytes) const {
  const auto it = sums.find(name);
  if (it == sums.end() || !it->is_number_unsigned())
    where.fail("the checksums attribute has no entry for /" + name);
  const uint32_t stored = it->get<uint32_t>(), computed = crc32(static_cast<const uint8_t*>(data), bytes);
  if (stored != computed)
    where.fail("checksum mismatch in /" + name + " (stored " + hex(stored) + ", computed " + hex(computed) +
               "): the data is damaged");
}

template <typename T>
std::vector<T> ShardReader::Impl::read(const std::string& name, const std::vector<int64_t>& dims,
                                       std::vector<hsize_t>* shape) {
  h5::Id d = h5::open_dataset(file.get(), name, where);
  const auto got = h5::check_shape(d.get(), name, dims, where);
  size_t count = 1;
  for (hsize_t n : got) count *= n;
  std::vector<T> values(count);
  h5::read_array(d.get(), name, h5::dtype_of<T>(), count, values.data(), where);
  check_sum(name, values.data(), count * sizeof(T));
  if (shape) *shape = got;
  return values;
}

std::vector<std::string> ShardReader::Impl::read_strings(const std::string& name, size_t rows) {
  h5::Id d = h5::open_dataset(file.get(), name, where);
  h5::check_shape(d.get(), name, {int64_t(rows)}, where);
  size_t width = 0;
  const auto bytes = h5::read_string_bytes(d.get(), name, rows, &width, where);
  check_sum(name, bytes.data(), bytes.size());
  return h5::split_strings(bytes, rows, width);
}

void ShardReader::Impl::open_frames(int64_t N) {
  h5::Id dapl = where.check(H5Pcreate(H5P_DATASET_ACCESS), H5Pclose, "cannot create dataset properties");
  where.check(H5Pset_chunk_cache(dapl.get(), 0, 0, 1.0), "cannot set the chunk cache");  // we read chunks directly
  frames = h5::open_dataset(file.get(), schema::kFrames, where, dapl.get());
  h5::check_shape(frames.get(), schema::kFrames, {N, meta.height, meta.width, 3}, where);
  h5::read_array(frames.get(), schema::kFrames, h5::Dtype::U8, 0, nullptr, where);  // type check only
  h5::Id dcpl = where.check(H5Dget_create_plist(frames.get()), H5Pclose, "cannot read the layout of /frames");
  hsize_t chunk[4] = {};
  const bool one_per_chunk = H5Pget_layout(dcpl.get()) == H5D_CHUNKED && H5Pget_chunk(dcpl.get(), 4, chunk) == 4 &&
                             chunk[0] == 1 && chunk[1] == hsize_t(meta.height) && chunk[2] == hsize_t(meta.width) &&
                             chunk[3] == 3;
  if (!one_per_chunk) where.fail("/frames is not stored one frame per chunk");
  unsigned flags = 0, cd[8];
  size_t ncd = 8;
  char name[64];
  if (H5Pget_nfilters(dcpl.get()) != 1 ||
      H5Pget_filter2(dcpl.get(), 0, &flags, &ncd, cd, sizeof name, name, nullptr) != H5Z_FILTER_DEFLATE)
    where.fail("/frames is not compressed with deflate alone");
}

void ShardReader::Impl::open() {
  const h5::Where& w = where;
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) w.fail("no such file");
  if (S_ISDIR(st.st_mode)) w.fail("is a folder, not a shard file");
  if (st.st_size == 0) w.fail("empty file (0 bytes), not an HDF5 shard");
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 == 0) w.fail("not an HDF5 file");
  if (is_hdf5 < 0) w.fail_hdf5("cannot read the file");
  h5::Id fapl = w.check(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "cannot create file properties");
  w.check(H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_STRONG), "cannot set the close degree");
  file = w.check(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose, "cannot open the HDF5 file");
  const hid_t root = file.get();

  // Root attributes: what this file is, then the shard-wide facts.
  const bool has_format = h5::has_attribute(root, "format", w);
  if (has_format) {
    const std::string format = h5::read_string_attribute(root, "format", w);
    if (format != schema::kFormat) w.fail("not a raygate shard (format is '" + format + "')");
  } else if (!h5::has_attribute(root, "schema_version", w)) {
    w.fail("not a raygate shard (no format or schema_version attribute)");
  }
  const int64_t version = h5::read_int_attribute(root, "schema_version", w);
  if (version > kSchemaVersion)
    w.fail("written by a newer raygate (schema " + std::to_string(version) + " > " + std::to_string(kSchemaVersion) +
           "); upgrade raygate to read it");
  if (version < 1) w.fail("unknown schema version " + std::to_string(version));
  meta.config_json = h5::read_string_attribute(root, "config", w);
  meta.tool_version = h5::read_string_attribute(root, "tool_version", w);
  const int64_t height = h5::read_int_attribute(root, "height", w), width = h5::read_int_attribute(root, "width", w);
  if (height < 1 || width < 1 || height > schema::kMaxImageSide || width > schema::kMaxImageSide)
    w.fail("frame size " + std::to_string(width) + "x" + std::to_string(height) + " is not valid");
  meta.height = int32_t(height);
  meta.width = int32_t(width);
  frame_bytes = size_t(height) * size_t(width) * 3;
  const int64_t N = h5::read_int_attribute(root, "num_steps", w), E = h5::read_int_attribute(root, "num_episodes", w);
  if (N < 0 || N >= kMaxRows) w.fail("num_steps " + std::to_string(N) + " is not valid");
  if (E < 0 || E >= kMaxRows) w.fail("num_episodes " + std::to_string(E) + " is not valid");
  if (h5::has_attribute(root, "vocabulary", w)) {
    const auto words = nlohmann::json::parse(h5::read_string_attribute(root, "vocabulary", w), nullptr, false);
    bool ok = words.is_array();
    for (const auto& word : ok ? words : nlohmann::json::array()) ok = ok && word.is_string() && !word.empty();
    if (!ok) w.fail("attribute 'vocabulary' is not a JSON list of words");
    meta.vocabulary = words.get<std::vector<std::string>>();
  }
  const auto checksums = nlohmann::json::parse(h5::read_string_attribute(root, "checksums", w), nullptr, false);
  if (!checksums.is_object() || checksums.value("algorithm", "") != "crc32" || !checksums.contains("datasets") ||
      !checksums["datasets"].is_object())
    w.fail("attribute 'checksums' is not a crc32 checksum table");
  sums = checksums["datasets"];

  // Per-step arrays.
  const auto oracle_action = read<uint8_t>(schema::kOracleAction, {N});
  const auto action = read<uint8_t>(schema::kAction, {N});
  const auto actor = read<uint8_t>(schema::kActor, {N});
  const auto episode = read<uint32_t>(schema::kEpisode, {N});
  const auto step = read<uint16_t>(schema::kStep, {N});
  frame_crc = read<uint32_t>(schema::kFrameChecksums, {N});
  open_frames(N);

  // Episode table.
  const std::string g = std::string(schema::kEpisodes) + "/";
  const int64_t K = kObjectsPerEpisode;
  const auto seed = read<uint64_t>(g + "seed", {E});
  const auto mode = read_strings(g + "mode", E);
  const auto split = read_strings(g + "split", E);
  const auto instruction_id = read<int32_t>(g + "instruction_id", {E});
  const auto instruction = read_strings(g + "instruction", E);
  std::vector<hsize_t> token_shape;
  const auto tokens = read<int32_t>(g + "tokens", {E, -1}, &token_shape);
  const size_t L = token_shape[1];
  const auto target_object = read<int32_t>(g + "target_object", {E});
  const auto target_slot = read<int32_t>(g + "target_slot", {E});
  const auto object_id = read<int32_t>(g + "object_id", {E, K});
  const auto object_xy = read<float>(g + "object_xy", {E, K, 2});
  const auto agent_start = read<float>(g + "agent_start", {E, 3});
  const auto outcome = read_strings(g + "outcome", E);
  const auto length = read<int32_t>(g + "length", {E});
  const auto round = read<int32_t>(g + "round", {E});
  const auto beta = read<float>(g + "beta", {E});
  const auto first_step = read<uint64_t>(g + "first_step", {E});

  steps.resize(N);
  for (int64_t i = 0; i < N; ++i) steps[i] = {oracle_action[i], action[i], actor[i], episode[i], step[i]};
  episodes.resize(E);
  uint64_t row = 0;
  for (int64_t i = 0; i < E; ++i) {
    EpisodeRecord& e = episodes[i];
    e.seed = seed[i];
    e.mode = mode[i];
    e.split = split[i];
    e.instruction_id = instruction_id[i];
    e.instruction = instruction[i];
    const int32_t* t = tokens.data() + i * L;
    size_t count = 0;
    while (count < L && t[count] != -1) ++count;
    for (size_t k = count; k < L; ++k)
      if (t[k] != -1) w.fail("/episodes/tokens row " + std::to_string(i) + " has a token after the -1 padding");
    e.tokens.assign(t, t + count);
    e.target_object = target_object[i];
    e.target_slot = target_slot[i];
    for (int k = 0; k < kObjectsPerEpisode; ++k)
      e.objects[k] = {object_id[i * K + k], object_xy[(i * K + k) * 2], object_xy[(i * K + k) * 2 + 1]};
    e.agent_x = agent_start[i * 3];
    e.agent_y = agent_start[i * 3 + 1];
    e.agent_heading = agent_start[i * 3 + 2];
    e.outcome = outcome[i];
    e.length = length[i];
    e.round = round[i];
    e.beta = beta[i];
    e.first_step = first_step[i];
    // Episodes own consecutive rows, in order, covering all N.
    const std::string at = "episode " + std::to_string(i) + ": ";
    if (e.first_step != row)
      w.fail(at + "first_step is " + std::to_string(e.first_step) + ", expected " + std::to_string(row));
    if (e.length < 0 || row + uint64_t(e.length) > uint64_t(N))
      w.fail(at + "length " + std::to_string(e.length) + " runs past the " + std::to_string(N) + " steps");
    for (uint64_t r = row; r < row + uint64_t(e.length); ++r)
      if (steps[r].episode != uint64_t(i))
        w.fail("/episode row " + std::to_string(r) + " is " + std::to_string(steps[r].episode) + ", expected " +
               std::to_string(i));
    const std::string problem = schema::episode_problem(e, steps, row, size_t(e.length), meta.vocabulary.size());
    if (!problem.empty()) w.fail(at + problem);
    row += uint64_t(e.length);
  }
  if (row != uint64_t(N))
    w.fail("the episodes cover " + std::to_string(row) + " steps, but the shard has " + std::to_string(N));
}

ShardReader::ShardReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  h5::quiet();
  impl_->path = path;
  impl_->where.file = path;
  std::lock_guard<std::mutex> lock(hdf5_mutex());
  try {
    impl_->open();
  } catch (const nlohmann::json::exception& e) {
    throw DatasetError(path + ": an attribute holds malformed JSON (" + e.what() + ")");
  }
}

ShardReader::~ShardReader() {
  if (!impl_) return;
  h5::quiet();
  std::lock_guard<std::mutex> lock(hdf5_mutex());
  impl_->frames.close();
  impl_->file.close();
}

ShardReader::ShardReader(ShardReader&&) noexcept = default;
ShardReader& ShardReader::operator=(ShardReader&&) noexcept = default;

const std::string& ShardReader::path() const { return impl_->path; }
const ShardMeta& ShardReader::meta() const { return impl_->meta; }
const std::vector<EpisodeRecord>& ShardReader::episodes() const { return impl_->episodes; }
const std::vector<StepRecord>& ShardReader::steps() const { return impl_->steps; }
size_t ShardReader::num_steps() const { return impl_->steps.size(); }
size_t ShardReader::frame_bytes() const { return impl_->frame_bytes; }
const std::vector<uint32_t>& ShardReader::frame_checksums() const { return impl_->frame_crc; }

CompressedFrame ShardReader::Impl::read_stored(size_t index) const {
  if (index >= steps.size())
    where.fail("frame " + std::to_string(index) + " is out of range (" + std::to_string(steps.size()) + " frames)");
  CompressedFrame c;
  {
    // (H5Dget_chunk_info_by_coord would give the address for a plain pread, but in HDF5
    // 1.10 it walks the whole chunk index: 50 us a call.)
    std::lock_guard<std::mutex> lock(hdf5_mutex());
    h5::quiet();
    const hsize_t offset[4] = {index, 0, 0, 0};
    hsize_t size = 0;
    if (H5Dget_chunk_storage_size(frames.get(), offset, &size) < 0 || size == 0)
      where.fail_hdf5(frame_name(index) + " has no stored chunk");
    if (size > frame_bytes + 1024)
      where.fail(frame_name(index) + " has a chunk of " + std::to_string(size) + " bytes, more than a frame");
    c.bytes.resize(size);
    uint32_t mask = 0;
    if (H5Dread_chunk(frames.get(), H5P_DEFAULT, offset, &mask, c.bytes.data()) < 0)
      where.fail_hdf5("cannot read " + frame_name(index));
    c.raw = mask & 1u;
  }
  c.crc32 = crc32(c.bytes.data(), c.bytes.size());
  if (c.crc32 != frame_crc[index])
    where.fail(frame_name(index) + ": chunk checksum mismatch (stored " + hex(frame_crc[index]) + ", computed " +
               hex(c.crc32) + "): the frame is damaged");
  return c;
}

CompressedFrame ShardReader::read_chunk(size_t index) const { return impl_->read_stored(index); }

std::vector<CompressedFrame> ShardReader::read_chunks(size_t first, size_t count) const {
  std::vector<CompressedFrame> chunks;
  chunks.reserve(count);
  for (size_t k = 0; k < count; ++k) chunks.push_back(impl_->read_stored(first + k));
  return chunks;
}

void ShardReader::read_frame(size_t index, uint8_t* out) const {
  const CompressedFrame c = read_chunk(index);
  if (!decompress_frame(c.bytes.data(), c.bytes.size(), c.raw, out, impl_->frame_bytes))
    impl_->where.fail(impl_->frame_name(index) + ": the chunk does not decompress to a " +
                      std::to_string(impl_->meta.width) + "x" + std::to_string(impl_->meta.height) + " frame");
}

void ShardReader::read_frames(const std::vector<size_t>& indices, uint8_t* out, int threads) const {
  const long n = long(indices.size());
  long first_bad = n;
  std::string error;
#pragma omp parallel for num_threads(std::max(1, threads)) schedule(dynamic, 1)
  for (long k = 0; k < n; ++k) {
    try {
      read_frame(indices[k], out + size_t(k) * impl_->frame_bytes);
    } catch (const std::exception& e) {
#pragma omp critical(raygate_read_frames)
      if (k < first_bad) {
        first_bad = k;
        error = e.what();
      }
    }
  }
  if (first_bad < n) throw DatasetError(error);
}

}  // namespace raygate::dataset
