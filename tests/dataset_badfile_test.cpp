// Bad files: every one gives a DatasetError with one line naming the file and the problem,
// never a crash and never an HDF5 error stack on stderr; verify_shard names the first bad
// item, and every flipped data chunk is caught.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>

#include "dataset/hdf5_io.hpp"
#include "dataset/verify.hpp"
#include "tests/dataset_fixture.hpp"

namespace raygate::dataset {
namespace {

using testing::file_bytes;
using testing::put_file_bytes;

// Everything written to fd 2 while alive.
class StderrCapture {
 public:
  StderrCapture() {
    std::fflush(stderr);
    saved_ = ::dup(2);
    file_ = std::tmpfile();
    ::dup2(::fileno(file_), 2);
  }
  std::string finish() {
    std::fflush(stderr);
    ::dup2(saved_, 2);
    ::close(saved_);
    std::string text;
    std::rewind(file_);
    for (int c; (c = std::fgetc(file_)) != EOF;) text += char(c);
    std::fclose(file_);
    return text;
  }

 private:
  int saved_ = -1;
  FILE* file_ = nullptr;
};

// The one-line error opening `path` gives (and that verify gives the same), asserting it
// names the file, and that HDF5 printed nothing.
std::string open_error(const std::string& path) {
  StderrCapture capture;
  std::string message;
  try {
    ShardReader r(path);
  } catch (const DatasetError& e) {
    message = e.what();
  }
  const VerifyReport v = verify_shard(path);
  EXPECT_EQ(capture.finish(), "");
  EXPECT_FALSE(message.empty()) << path << " opened without error";
  EXPECT_EQ(message.rfind(path + ": ", 0), 0u) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  EXPECT_FALSE(v.ok);
  EXPECT_EQ(v.problem, message);
  return message;
}

// The first bad item verify reports (full decode), asserting HDF5 printed nothing.
std::string verify_problem(const std::string& path) {
  StderrCapture capture;
  const VerifyReport v = verify_shard(path, {2, true});
  EXPECT_EQ(capture.finish(), "");
  EXPECT_FALSE(v.ok) << path << " verified";
  EXPECT_EQ(v.problem.find('\n'), std::string::npos) << v.problem;
  return v.problem;
}

#define EXPECT_HAS(text, words) EXPECT_NE((text).find(words), std::string::npos) << (text)

struct Chunk {
  haddr_t address = 0;
  hsize_t size = 0;
};

Chunk chunk_of(const std::string& path, const char* dataset, std::vector<hsize_t> offset) {
  h5::quiet();
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  const hid_t d = H5Dopen2(f, dataset, H5P_DEFAULT);
  unsigned mask = 0;
  Chunk c;
  EXPECT_GE(H5Dget_chunk_info_by_coord(d, offset.data(), &mask, &c.address, &c.size), 0);
  H5Dclose(d);
  H5Fclose(f);
  return c;
}

void flip(const std::string& path, uint64_t at, uint8_t mask = 0x10) {
  auto bytes = file_bytes(path);
  ASSERT_LT(at, bytes.size());
  bytes[at] ^= mask;
  put_file_bytes(path, bytes);
}

// Opens a copy read-write for surgery with the plain HDF5 API.
template <typename Surgery>
std::string altered(const std::string& good, const std::string& name, Surgery surgery) {
  const std::string path = std::filesystem::path(good).parent_path() / name;
  std::filesystem::copy_file(good, path, std::filesystem::copy_options::overwrite_existing);
  h5::quiet();
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  EXPECT_GE(f, 0);
  surgery(f);
  EXPECT_GE(H5Fclose(f), 0);
  return path;
}

template <typename T>
void replace_dataset(hid_t f, const char* name, hid_t type, const std::vector<T>& values, hid_t memtype) {
  ASSERT_GE(H5Ldelete(f, name, H5P_DEFAULT), 0);
  const hsize_t n = values.size();
  const hid_t space = H5Screate_simple(1, &n, nullptr);
  const hid_t d = H5Dcreate2(f, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(H5Dwrite(d, memtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), 0);
  H5Dclose(d);
  H5Sclose(space);
}

// Rewrites the checksum of one dataset, so a value check (not the checksum) must catch it.
void set_checksum(hid_t f, const std::string& name, uint32_t crc) {
  const h5::Where w{"surgery"};
  auto sums = nlohmann::json::parse(h5::read_string_attribute(f, "checksums", w));
  sums["datasets"][name] = crc;
  ASSERT_GE(H5Adelete(f, "checksums"), 0);
  h5::write_attribute(f, "checksums", sums.dump(), w);
}

class BadFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    content_ = testing::make_content(4, 31);
    good_ = dir_ / "good.h5";
    testing::write_shard(good_, content_);
    n_ = content_.num_steps();
  }
  std::string copy(const std::string& name) {
    const std::string path = dir_ / name;
    std::filesystem::copy_file(good_, path, std::filesystem::copy_options::overwrite_existing);
    return path;
  }

  testing::ScratchDir dir_;
  testing::ShardContent content_;
  std::string good_;
  size_t n_ = 0;
};

TEST_F(BadFiles, GoodShardVerifies) {
  StderrCapture capture;
  const auto v = verify_shard(good_, {2, true});
  EXPECT_EQ(capture.finish(), "");
  EXPECT_TRUE(v.ok) << v.problem;
  EXPECT_EQ(v.steps, n_);
}

TEST_F(BadFiles, EmptyFile) {
  put_file_bytes(dir_ / "empty.h5", {});
  EXPECT_HAS(open_error(dir_ / "empty.h5"), "empty file");
}

TEST_F(BadFiles, RandomBytesAndTextAreNotHdf5) {
  std::mt19937 rng(1);
  std::vector<uint8_t> noise(100000);
  for (auto& b : noise) b = uint8_t(rng());
  put_file_bytes(dir_ / "noise.h5", noise);
  EXPECT_HAS(open_error(dir_ / "noise.h5"), "not an HDF5 file");
  const std::string text = "episode,action\n1,2\n";
  put_file_bytes(dir_ / "text.h5", std::vector<uint8_t>(text.begin(), text.end()));
  EXPECT_HAS(open_error(dir_ / "text.h5"), "not an HDF5 file");
  EXPECT_HAS(open_error(dir_ / "nothing.h5"), "no such file");
  EXPECT_HAS(open_error(dir_.path()), "folder");
}

TEST_F(BadFiles, TruncatedAtManyPointsNeverOpens) {
  const auto bytes = file_bytes(good_);
  for (double share : {0.0001, 0.001, 0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99, 0.9999}) {
    const size_t cut = std::max<size_t>(1, size_t(double(bytes.size()) * share));
    const std::string path = dir_ / ("cut" + std::to_string(cut) + ".h5");
    put_file_bytes(path, std::vector<uint8_t>(bytes.begin(), bytes.begin() + long(cut)));
    const std::string e = open_error(path);
    EXPECT_TRUE(e.find("truncated") != std::string::npos || e.find("not an HDF5 file") != std::string::npos ||
                e.find("cannot open") != std::string::npos)
        << e;
  }
}

TEST_F(BadFiles, EveryFlippedFrameChunkIsNamed) {
  for (size_t i = 0; i < n_; ++i) {
    const std::string path = copy("frame" + std::to_string(i) + ".h5");
    const Chunk c = chunk_of(path, "frames", {i, 0, 0, 0});
    flip(path, c.address + c.size / 2);
    const std::string p = verify_problem(path);
    EXPECT_HAS(p, "frame " + std::to_string(i) + " (episode");
    EXPECT_HAS(p, "checksum mismatch");
    std::vector<uint8_t> frame(size_t(content_.meta.height) * content_.meta.width * 3);
    const ShardReader r(path);  // the small arrays are fine: it opens, but the frame is refused
    EXPECT_THROW(r.read_frame(i, frame.data()), DatasetError);
    if (i > 0) {
      EXPECT_NO_THROW(r.read_frame(i - 1, frame.data()));
    }
    std::filesystem::remove(path);
  }
}

TEST_F(BadFiles, FlippedSmallArrayChunksAreNamed) {
  for (const char* name : {"action", "oracle_action", "actor", "episode", "step", "checksums/frames", "episodes/seed",
                           "episodes/tokens", "episodes/mode", "episodes/object_xy", "episodes/first_step"}) {
    const std::string path = copy("array.h5");
    const Chunk c = chunk_of(path, name, std::vector<hsize_t>(std::string(name) == "episodes/object_xy" ? 3 :
                                                              std::string(name) == "episodes/tokens" ? 2 : 1, 0));
    flip(path, c.address + c.size / 2);
    EXPECT_HAS(open_error(path), std::string("/") + name);
  }
}

TEST_F(BadFiles, FlipsAnywhereAreCaughtOrHarmless) {
  // Flip bytes all over the metadata (everything but frame chunks, which the test above
  // covers): each flip must be reported, or leave every value and frame as it was.
  const auto bytes = file_bytes(good_);
  std::set<uint64_t> frame_bytes;
  for (size_t i = 0; i < n_; ++i) {
    const Chunk c = chunk_of(good_, "frames", {i, 0, 0, 0});
    for (uint64_t a = c.address; a < c.address + c.size; ++a) frame_bytes.insert(a);
  }
  const ShardReader ref(good_);
  std::vector<uint8_t> want(ref.frame_bytes()), got(ref.frame_bytes());
  // 250 random places; RAYGATE_EXHAUSTIVE_FLIPS=1: every byte outside the frame chunks.
  std::vector<uint64_t> places;
  std::mt19937_64 rng(7);
  if (std::getenv("RAYGATE_EXHAUSTIVE_FLIPS")) {
    for (uint64_t at = 0; at < bytes.size(); ++at)
      if (!frame_bytes.count(at)) places.push_back(at);
  } else {
    while (places.size() < 250) {
      const uint64_t at = rng() % bytes.size();
      if (!frame_bytes.count(at)) places.push_back(at);
    }
  }
  int caught = 0, harmless = 0;
  for (const uint64_t at : places) {
    const std::string path = dir_ / "flip.h5";
    auto b = bytes;
    b[at] ^= uint8_t(1u << (at % 8));
    put_file_bytes(path, b);
    StderrCapture capture;
    const VerifyReport v = verify_shard(path, {1, true});
    std::string fresh;
    if (v.ok) {  // then it must read back exactly as before
      const ShardReader r(path);
      EXPECT_EQ(r.meta().config_json, ref.meta().config_json) << "byte " << at;
      EXPECT_EQ(r.meta().vocabulary, ref.meta().vocabulary) << "byte " << at;
      ASSERT_EQ(r.num_steps(), ref.num_steps()) << "byte " << at;
      for (size_t i = 0; i < r.num_steps(); ++i) {
        EXPECT_EQ(r.steps()[i].action, ref.steps()[i].action) << "byte " << at;
        EXPECT_EQ(r.steps()[i].oracle_action, ref.steps()[i].oracle_action) << "byte " << at;
        r.read_frame(i, got.data());
        ref.read_frame(i, want.data());
        ASSERT_EQ(got, want) << "byte " << at;
      }
      for (size_t e = 0; e < r.episodes().size(); ++e) {
        EXPECT_EQ(r.episodes()[e].instruction, ref.episodes()[e].instruction) << "byte " << at;
        EXPECT_EQ(r.episodes()[e].seed, ref.episodes()[e].seed) << "byte " << at;
        EXPECT_EQ(r.episodes()[e].tokens, ref.episodes()[e].tokens) << "byte " << at;
      }
      ++harmless;
    } else {
      EXPECT_EQ(v.problem.rfind(path + ": ", 0), 0u) << v.problem;
      EXPECT_EQ(v.problem.find('\n'), std::string::npos) << v.problem;
      ++caught;
    }
    EXPECT_EQ(capture.finish(), "") << "byte " << at;
  }
  std::printf("metadata flips: %zu places of %zu bytes (%zu in frame chunks): %d caught, %d harmless\n",
              places.size(), bytes.size(), frame_bytes.size(), caught, harmless);
  EXPECT_GT(caught, int(places.size()) * 2 / 3);
}

TEST_F(BadFiles, FlipsInAttributesAreCaught) {
  // Attribute text sits in the root object header, under its checksum.
  const auto bytes = file_bytes(good_);
  for (const std::string& needle : {std::string("raygate-shard"), content_.meta.config_json, std::string("crc32")}) {
    const auto it = std::search(bytes.begin(), bytes.end(), needle.begin(), needle.end());
    ASSERT_NE(it, bytes.end()) << needle;
    const std::string path = copy("attr.h5");
    flip(path, uint64_t(it - bytes.begin()) + needle.size() / 2, 0x01);
    EXPECT_HAS(open_error(path), "checksum");
  }
}

TEST_F(BadFiles, MissingDatasetOrGroup) {
  EXPECT_HAS(open_error(altered(good_, "no_action.h5", [](hid_t f) { H5Ldelete(f, "action", H5P_DEFAULT); })),
             "missing dataset /action");
  EXPECT_HAS(open_error(altered(good_, "no_frames.h5", [](hid_t f) { H5Ldelete(f, "frames", H5P_DEFAULT); })),
             "missing dataset /frames");
  EXPECT_HAS(open_error(altered(good_, "no_group.h5", [](hid_t f) { H5Ldelete(f, "episodes", H5P_DEFAULT); })),
             "missing group /episodes");
  EXPECT_HAS(open_error(altered(good_, "no_col.h5", [](hid_t f) { H5Ldelete(f, "episodes/beta", H5P_DEFAULT); })),
             "missing dataset /episodes/beta");
  EXPECT_HAS(open_error(altered(good_, "no_attr.h5", [](hid_t f) { H5Adelete(f, "num_steps"); })),
             "attribute 'num_steps' is missing");
}

TEST_F(BadFiles, WrongTypeOrShape) {
  const size_t n = n_;
  EXPECT_HAS(open_error(altered(good_, "type.h5",
                                [n](hid_t f) {
                                  replace_dataset(f, "action", H5T_STD_I32LE, std::vector<int32_t>(n, 1),
                                                  H5T_NATIVE_INT32);
                                })),
             "/action has type int32, expected uint8");
  EXPECT_HAS(open_error(altered(good_, "float.h5",
                                [n](hid_t f) {
                                  replace_dataset(f, "step", H5T_IEEE_F64LE, std::vector<double>(n, 1),
                                                  H5T_NATIVE_DOUBLE);
                                })),
             "/step has type float64, expected uint16");
  EXPECT_HAS(open_error(altered(good_, "shape.h5",
                                [n](hid_t f) {
                                  replace_dataset(f, "step", H5T_STD_U16LE, std::vector<uint16_t>(n - 1, 0),
                                                  H5T_NATIVE_UINT16);
                                })),
             "/step has shape [" + std::to_string(n - 1) + "], expected [" + std::to_string(n) + "]");
  EXPECT_HAS(open_error(altered(good_, "attr_type.h5",
                                [](hid_t f) {
                                  H5Adelete(f, "height");
                                  h5::write_attribute(f, "height", "tall", h5::Where{"x"});
                                })),
             "attribute 'height' has type fixed-length string, expected an integer");
}

TEST_F(BadFiles, ValuesOutOfRangeWithValidChecksums) {
  const size_t n = n_;
  EXPECT_HAS(open_error(altered(good_, "action5.h5",
                                [n](hid_t f) {
                                  std::vector<uint8_t> v(n, 0);
                                  v[2] = 5;
                                  replace_dataset(f, "action", H5T_STD_U8LE, v, H5T_NATIVE_UINT8);
                                  set_checksum(f, "action", crc32(v.data(), v.size()));
                                })),
             "action 5 is outside 0-2");
  EXPECT_HAS(open_error(altered(good_, "episode.h5",
                                [n](hid_t f) {
                                  std::vector<uint32_t> v(n, 0);
                                  replace_dataset(f, "episode", H5T_STD_U32LE, v, H5T_NATIVE_UINT32);
                                  set_checksum(f, "episode", crc32(reinterpret_cast<uint8_t*>(v.data()), n * 4));
                                })),
             "/episode row");
  EXPECT_HAS(open_error(altered(good_, "sum.h5", [](hid_t f) { set_checksum(f, "actor", 12345); })),
             "checksum mismatch in /actor");
}

TEST_F(BadFiles, SchemaFromTheFutureOrNotAShard) {
  const std::string future = altered(good_, "future.h5", [](hid_t f) {
    H5Adelete(f, "schema_version");
    h5::write_attribute(f, "schema_version", 2, h5::Dtype::I32, h5::Where{"x"});
  });
  EXPECT_HAS(open_error(future), "written by a newer raygate (schema 2 > 1)");
  const std::string other = altered(good_, "other.h5", [](hid_t f) {
    H5Adelete(f, "format");
    h5::write_attribute(f, "format", "raygate-checkpoint", h5::Where{"x"});
  });
  EXPECT_HAS(open_error(other), "not a raygate shard (format is 'raygate-checkpoint')");
  const std::string plain = dir_ / "plain.h5";
  H5Fclose(H5Fcreate(plain.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
  EXPECT_HAS(open_error(plain), "not a raygate shard");
}

}  // namespace
}  // namespace raygate::dataset
