#pragma once
// The one thin layer over the HDF5 C API, for shards, checkpoints and predictions: owned
// identifiers, HDF5 kept quiet (its error stack is never printed), and every failed call
// turned into a DatasetError that names the file and what failed. Typed helpers write and
// check arrays and attributes; dataset/hdf5_file.hpp opens whole files by path on top.
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "dataset/dataset_error.hpp"

namespace raygate::dataset::h5 {

// Turns off HDF5's automatic error printing for the calling thread (HDF5 keeps one error
// stack per thread). Every public entry point of the library calls it.
void quiet();

// An owned HDF5 identifier, closed by the function it was made with.
class Id {
 public:
  using Closer = herr_t (*)(hid_t);
  Id() = default;
  Id(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  ~Id() { close(); }
  Id(Id&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), closer_(o.closer_) {}
  Id& operator=(Id&& o) noexcept {
    if (this != &o) {
      close();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      closer_ = o.closer_;
    }
    return *this;
  }
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;

  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  // Closes now; returns the closer's status (negative on failure, e.g. a failed flush).
  herr_t close() {
    herr_t status = 0;
    if (id_ >= 0 && closer_) status = closer_(id_);
    id_ = H5I_INVALID_HID;
    return status;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

// Where errors happen: the file they are about.
struct Where {
  std::string file;
  [[noreturn]] void fail(const std::string& what) const;           // "file: what"
  [[noreturn]] void fail_hdf5(const std::string& what) const;      // plus HDF5's deepest reason
  Id check(hid_t id, Id::Closer closer, const std::string& what) const {
    if (id < 0) fail_hdf5(what);
    return Id(id, closer);
  }
  void check(herr_t status, const std::string& what) const {
    if (status < 0) fail_hdf5(what);
  }
};

// The deepest message on this thread's HDF5 error stack, made one line and short
// ("file signature not found", "No space left on device"), or "" when there is none.
std::string last_error();

// Element types of the schema.
enum class Dtype { U8, U16, U32, U64, I32, I64, F32, String };
const char* to_string(Dtype t);
template <typename T>
constexpr Dtype dtype_of();
template <> constexpr Dtype dtype_of<uint8_t>() { return Dtype::U8; }
template <> constexpr Dtype dtype_of<uint16_t>() { return Dtype::U16; }
template <> constexpr Dtype dtype_of<uint32_t>() { return Dtype::U32; }
template <> constexpr Dtype dtype_of<uint64_t>() { return Dtype::U64; }
template <> constexpr Dtype dtype_of<int32_t>() { return Dtype::I32; }
template <> constexpr Dtype dtype_of<int64_t>() { return Dtype::I64; }
template <> constexpr Dtype dtype_of<float>() { return Dtype::F32; }
hid_t file_type(Dtype t);    // little-endian standard type (not for String)
hid_t memory_type(Dtype t);  // native type (not for String)
// "uint8", "int32", "float32", "string", "variable-length string", "compound", ...
std::string describe_type(hid_t type);

// Property lists used for every object: no timestamps (identical inputs give identical
// files), links and attributes kept compact inside checksummed object headers.
Id group_creation(const Where& w);
// Link creation that makes the missing groups on the way ("optimizer/square_avg/fc.bias").
Id intermediate_groups(const Where& w);

// How an array is stored: chunked and deflate-compressed without timestamps (shards), or
// contiguous with HDF5's defaults (checkpoints: read whole, noise-like floats).
enum class Storage { Compressed, Contiguous };

// Creates a dataset of `dims` (a scalar when empty; missing groups on the way to `name` are
// created) and writes `data` (C order).
void write_array(hid_t parent, const std::string& name, Dtype type, const std::vector<hsize_t>& dims,
                 const void* data, const Where& w, Storage storage = Storage::Compressed);
// Fixed-length, NUL-padded ASCII strings (width = the longest, at least 1). Returns the
// bytes written (rows * width), over which the checksum is taken.
std::vector<uint8_t> write_strings(hid_t parent, const std::string& name, const std::vector<std::string>& values,
                                   const Where& w);

// Opens `path` (relative to the file root) as a dataset; names it when missing or not a
// dataset.
Id open_dataset(hid_t file, const std::string& path, const Where& w, hid_t access = H5P_DEFAULT);
// The dataset's shape, checked to have rank dims.size() and these dims (-1: any).
std::vector<hsize_t> check_shape(hid_t dset, const std::string& path, const std::vector<int64_t>& dims,
                                 const Where& w);
// Checks the element type and reads the whole dataset (shape already checked).
void read_array(hid_t dset, const std::string& path, Dtype type, size_t count, void* out, const Where& w);
// Fixed-length strings: the raw rows * width bytes and their width.
std::vector<uint8_t> read_string_bytes(hid_t dset, const std::string& path, size_t rows, size_t* width,
                                       const Where& w);
std::vector<std::string> split_strings(const std::vector<uint8_t>& bytes, size_t rows, size_t width);

// How a string attribute is stored: fixed length, inside the checksummed object header
// (shards), or variable length, which h5py reads as str rather than bytes (checkpoints).
enum class Text { Fixed, Variable };

// Scalar attributes. Integers are written from int64 into `type`; a uint64 from uint64.
void write_attribute(hid_t obj, const std::string& name, int64_t value, Dtype type, const Where& w);
void write_attribute(hid_t obj, const std::string& name, uint64_t value, const Where& w);
void write_attribute(hid_t obj, const std::string& name, const std::string& value, const Where& w,
                     Text text = Text::Fixed);
bool has_attribute(hid_t obj, const std::string& name, const Where& w);
int64_t read_int_attribute(hid_t obj, const std::string& name, const Where& w);
uint64_t read_uint64_attribute(hid_t obj, const std::string& name, const Where& w);
std::string read_string_attribute(hid_t obj, const std::string& name, const Where& w);

}  // namespace raygate::dataset::h5
