#pragma once
// A whole HDF5 file opened or created by path, for the files raygate writes besides shards:
// checkpoints and predictions. Named datasets (paths from the root, e.g.
// "optimizer/square_avg/fc.bias") are written and read whole or by rows; every failure is a
// DatasetError "<path>: <what>". Built on dataset/hdf5_io.hpp; writers create the file at a
// temporary path inside base/atomic_file.hpp's replace_file.
#include <cstdint>
#include <string>
#include <vector>

#include "dataset/hdf5_io.hpp"

namespace raygate::dataset::h5 {

class File {
 public:
  static File create(const std::string& path);  // truncates
  static File open_read(const std::string& path);
  const std::string& path() const { return where_.file; }
  const Where& where() const { return where_; }
  hid_t id() const { return file_.get(); }
  // Flushes and closes; throws on failure (so a failed close is never silent).
  void close();
  [[noreturn]] void fail(const std::string& what) const { where_.fail(what); }

  // Attributes of the root or any object: strings of variable length (h5py reads str),
  // integers as int64, checksums as uint64.
  void write_string_attr(hid_t obj, const std::string& name, const std::string& value) const;
  void write_int_attr(hid_t obj, const std::string& name, int64_t value) const;
  void write_uint64_attr(hid_t obj, const std::string& name, uint64_t value) const;
  bool has_attr(hid_t obj, const std::string& name) const;
  std::string read_string_attr(hid_t obj, const std::string& name) const;
  int64_t read_int_attr(hid_t obj, const std::string& name) const;
  uint64_t read_uint64_attr(hid_t obj, const std::string& name) const;

  Id create_group(const std::string& name) const;
  Id open_group(const std::string& name) const;
  Id open_dataset(const std::string& name) const;

  // Whole contiguous datasets (a scalar for an empty shape).
  void write_float(const std::string& name, const std::vector<uint64_t>& shape, const float* data) const;
  void write_int32(const std::string& name, const std::vector<uint64_t>& shape, const int32_t* data) const;
  // Datasets written by rows: created with their final shape, then filled row range by row
  // range (chunked, compressed).
  void create_float(const std::string& name, const std::vector<uint64_t>& shape) const;
  void create_int32(const std::string& name, const std::vector<uint64_t>& shape) const;
  void write_float_rows(const std::string& name, uint64_t first, uint64_t rows, const float* data) const;
  void write_int32_rows(const std::string& name, uint64_t first, uint64_t rows, const int32_t* data) const;

  bool exists(const std::string& name) const;
  std::vector<uint64_t> shape_of(const std::string& name) const;
  // The stored type must be exactly float32 / int32 (HDF5 would convert float64 silently).
  std::vector<float> read_float(const std::string& name, std::vector<uint64_t>* shape = nullptr) const;
  std::vector<int32_t> read_int32(const std::string& name, std::vector<uint64_t>* shape = nullptr) const;
  // Names of the datasets / subgroups directly in `group` ("/" for the root), in name order.
  std::vector<std::string> dataset_names(const std::string& group) const;
  std::vector<std::string> group_names(const std::string& group) const;

 private:
  Where where_;
  Id file_;
  std::vector<std::string> list(const std::string& group, H5O_type_t type) const;
};

}  // namespace raygate::dataset::h5
