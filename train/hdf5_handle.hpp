#pragma once
// A few HDF5 C API wrappers for the trainer's own files (checkpoints, predictions): an
// owning handle, and reads/writes that turn any failure into one std::runtime_error line
// naming the file. HDF5's own error stack printing is switched off (H5Eset_auto2).
#include <cstdint>
#include <string>
#include <vector>

#include <hdf5.h>

namespace raygate::train::h5 {

// Owns one hid_t and closes it with the right H5?close.
class Handle {
 public:
  Handle() = default;
  explicit Handle(hid_t id) : id_(id) {}
  ~Handle() { reset(); }
  Handle(Handle&& o) noexcept : id_(o.id_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      o.id_ = -1;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;

  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  void reset();
  hid_t release() {
    hid_t id = id_;
    id_ = -1;
    return id;
  }

 private:
  hid_t id_ = -1;
};

// Switches off HDF5's printing of error stacks for the calling thread.
void silence_errors();

// A file for reading/writing; `path` is what error messages name.
class File {
 public:
  static File create(const std::string& path);  // truncates
  static File open_read(const std::string& path);
  const std::string& path() const { return path_; }
  hid_t id() const { return file_.get(); }
  // Flushes and closes; throws on failure (so a failed close is never silent).
  void close();

  // Root (or any object's) attributes.
  void write_string_attr(hid_t obj, const std::string& name, const std::string& value) const;
  void write_int_attr(hid_t obj, const std::string& name, int64_t value) const;
  void write_uint64_attr(hid_t obj, const std::string& name, uint64_t value) const;
  bool has_attr(hid_t obj, const std::string& name) const;
  std::string read_string_attr(hid_t obj, const std::string& name) const;
  int64_t read_int_attr(hid_t obj, const std::string& name) const;
  uint64_t read_uint64_attr(hid_t obj, const std::string& name) const;

  // Datasets. `name` may contain '/': intermediate groups are created. Data is row-major.
  void write_float(const std::string& name, const std::vector<uint64_t>& shape, const float* data) const;
  void write_int32(const std::string& name, const std::vector<uint64_t>& shape, const int32_t* data) const;
  // Row-streamed datasets: create with the full shape, then write rows [first, first + rows)
  // (each row is the product of the other dimensions). Chunked by rows, deflate-compressed.
  void create_float(const std::string& name, const std::vector<uint64_t>& shape) const;
  void create_int32(const std::string& name, const std::vector<uint64_t>& shape) const;
  void write_float_rows(const std::string& name, uint64_t first, uint64_t rows, const float* data) const;
  void write_int32_rows(const std::string& name, uint64_t first, uint64_t rows, const int32_t* data) const;
  bool exists(const std::string& name) const;
  std::vector<uint64_t> shape_of(const std::string& name) const;
  // Reads a float32 dataset (converts any float type HDF5 can convert; refuses integers).
  std::vector<float> read_float(const std::string& name, std::vector<uint64_t>* shape = nullptr) const;
  std::vector<int32_t> read_int32(const std::string& name, std::vector<uint64_t>* shape = nullptr) const;
  // Names of the datasets directly in group `group` ("/" for the root), in name order.
  std::vector<std::string> dataset_names(const std::string& group) const;
  // Names of the subgroups directly in `group`, in name order.
  std::vector<std::string> group_names(const std::string& group) const;

  [[noreturn]] void fail(const std::string& what) const;

 private:
  std::string path_;
  Handle file_;
  std::vector<std::string> list(const std::string& group, H5O_type_t type) const;
};

// Files are written to temporary_path(final) (same folder, so rename is atomic), fsynced,
// then rename_over() moves them into place and fsyncs the folder: a crash leaves either the
// old file or the new one whole, never a partial file under the final name.
std::string temporary_path(const std::string& final_path);
void fsync_file(const std::string& path);
void rename_over(const std::string& from, const std::string& to);

}  // namespace raygate::train::h5
