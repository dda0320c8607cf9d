#include "dataset/hdf5_file.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace raygate::dataset::h5 {
namespace {

// Chunks of a row dataset: about 16 KiB of rows, so a batch of rows fills whole chunks.
constexpr hsize_t kRowChunkBytes = 16384;
constexpr unsigned kRowDeflateLevel = 4;

std::vector<hsize_t> dims_of(const std::vector<uint64_t>& shape) { return {shape.begin(), shape.end()}; }

}  // namespace

File File::create(const std::string& path) {
  quiet();
  File f;
  f.where_.file = path;
  f.file_ = f.where_.check(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose,
                           "cannot create HDF5 file");
  return f;
}

File File::open_read(const std::string& path) {
  quiet();
  File f;
  f.where_.file = path;
  if (::access(path.c_str(), R_OK) != 0) f.fail(std::string("cannot open: ") + std::strerror(errno));
  if (H5Fis_hdf5(path.c_str()) <= 0) f.fail("not an HDF5 file");
  f.file_ = f.where_.check(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, "cannot open HDF5 file");
  return f;
}

void File::close() {
  if (!file_.valid()) return;
  where_.check(H5Fflush(file_.get(), H5F_SCOPE_LOCAL), "cannot flush (disk full?)");
  // H5Fclose's result is what tells about late write errors.
  where_.check(file_.close(), "cannot close (disk full?)");
}

void File::write_string_attr(hid_t obj, const std::string& name, const std::string& value) const {
  write_attribute(obj, name, value, where_, Text::Variable);
}
void File::write_int_attr(hid_t obj, const std::string& name, int64_t value) const {
  write_attribute(obj, name, value, Dtype::I64, where_);
}
void File::write_uint64_attr(hid_t obj, const std::string& name, uint64_t value) const {
  write_attribute(obj, name, value, where_);
}
bool File::has_attr(hid_t obj, const std::string& name) const { return has_attribute(obj, name, where_); }
std::string File::read_string_attr(hid_t obj, const std::string& name) const {
  return read_string_attribute(obj, name, where_);
}
int64_t File::read_int_attr(hid_t obj, const std::string& name) const { return read_int_attribute(obj, name, where_); }
uint64_t File::read_uint64_attr(hid_t obj, const std::string& name) const {
  return read_uint64_attribute(obj, name, where_);
}

Id File::create_group(const std::string& name) const {
  return where_.check(H5Gcreate2(id(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose,
                      "cannot create group /" + name);
}

Id File::open_group(const std::string& name) const {
  return where_.check(H5Gopen2(id(), name.c_str(), H5P_DEFAULT), H5Gclose, "missing group '" + name + "'");
}

Id File::open_dataset(const std::string& name) const { return h5::open_dataset(id(), name, where_); }

void File::write_float(const std::string& name, const std::vector<uint64_t>& shape, const float* data) const {
  write_array(id(), name, Dtype::F32, dims_of(shape), data, where_, Storage::Contiguous);
}

void File::write_int32(const std::string& name, const std::vector<uint64_t>& shape, const int32_t* data) const {
  write_array(id(), name, Dtype::I32, dims_of(shape), data, where_, Storage::Contiguous);
}

namespace {

void create_rows(const File& f, const std::string& name, const std::vector<uint64_t>& shape, Dtype type) {
  const Where& w = f.where();
  if (shape.empty()) w.fail("row dataset " + name + " needs at least one dimension");
  const std::vector<hsize_t> dims = dims_of(shape);
  Id space = w.check(H5Screate_simple(int(dims.size()), dims.data(), nullptr), H5Sclose,
                     "cannot create the dataspace of " + name);
  Id dcpl = w.check(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "cannot create dataset properties");
  if (dims[0] > 0) {
    std::vector<hsize_t> chunk = dims;
    hsize_t row = 1;
    for (size_t i = 1; i < dims.size(); ++i) row *= dims[i];
    chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(dims[0], std::max<hsize_t>(1, kRowChunkBytes / std::max<hsize_t>(row, 1))));
    w.check(H5Pset_chunk(dcpl.get(), int(chunk.size()), chunk.data()), "cannot set chunking");
    w.check(H5Pset_deflate(dcpl.get(), kRowDeflateLevel), "cannot set the deflate filter");
  }
  Id lcpl = intermediate_groups(w);
  w.check(H5Dcreate2(f.id(), name.c_str(), file_type(type), space.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT),
          H5Dclose, "cannot create dataset " + name);
}

void write_rows(const File& f, const std::string& name, uint64_t first, uint64_t rows, Dtype type, const void* data) {
  if (rows == 0) return;
  const Where& w = f.where();
  Id ds = f.open_dataset(name);
  Id space = w.check(H5Dget_space(ds.get()), H5Sclose, "cannot read the shape of " + name);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 1) w.fail_hdf5("cannot read the shape of " + name);
  std::vector<hsize_t> dims(rank), start(rank, 0);
  w.check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), "cannot read the shape of " + name);
  if (first + rows > dims[0]) w.fail("rows past the end of " + name);
  std::vector<hsize_t> count = dims;
  start[0] = first;
  count[0] = rows;
  w.check(H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
          "cannot select rows of " + name);
  Id mem = w.check(H5Screate_simple(rank, count.data(), nullptr), H5Sclose, "cannot create the dataspace of " + name);
  w.check(H5Dwrite(ds.get(), memory_type(type), mem.get(), space.get(), H5P_DEFAULT, data),
          "cannot write dataset " + name + " (disk full?)");
}

template <class T>
std::vector<T> read_whole(const File& f, const std::string& name, std::vector<uint64_t>* shape_out) {
  const std::vector<uint64_t> shape = f.shape_of(name);
  Id ds = f.open_dataset(name);
  size_t n = 1;
  for (auto d : shape) n *= d;
  std::vector<T> out(n);
  read_array(ds.get(), name, dtype_of<T>(), n, out.data(), f.where());
  if (shape_out) *shape_out = shape;
  return out;
}

}  // namespace

void File::create_float(const std::string& name, const std::vector<uint64_t>& shape) const {
  create_rows(*this, name, shape, Dtype::F32);
}
void File::create_int32(const std::string& name, const std::vector<uint64_t>& shape) const {
  create_rows(*this, name, shape, Dtype::I32);
}
void File::write_float_rows(const std::string& name, uint64_t first, uint64_t rows, const float* data) const {
  write_rows(*this, name, first, rows, Dtype::F32, data);
}
void File::write_int32_rows(const std::string& name, uint64_t first, uint64_t rows, const int32_t* data) const {
  write_rows(*this, name, first, rows, Dtype::I32, data);
}

bool File::exists(const std::string& name) const {
  // Each link on the way, as H5Lexists requires.
  for (size_t at = name.find('/');; at = name.find('/', at + 1)) {
    const std::string prefix = name.substr(0, at);
    if (!prefix.empty()) {
      const htri_t found = H5Lexists(id(), prefix.c_str(), H5P_DEFAULT);
      if (found < 0) where_.fail_hdf5("cannot look up /" + prefix);
      if (found == 0) return false;
    }
    if (at == std::string::npos) return true;
  }
}

std::vector<uint64_t> File::shape_of(const std::string& name) const {
  Id ds = open_dataset(name);
  Id space = where_.check(H5Dget_space(ds.get()), H5Sclose, "cannot read the shape of '" + name + "'");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) where_.fail_hdf5("cannot read the shape of '" + name + "'");
  std::vector<hsize_t> dims(rank);
  where_.check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), "cannot read the shape of '" + name + "'");
  return {dims.begin(), dims.end()};
}

std::vector<float> File::read_float(const std::string& name, std::vector<uint64_t>* shape) const {
  return read_whole<float>(*this, name, shape);
}

std::vector<int32_t> File::read_int32(const std::string& name, std::vector<uint64_t>* shape) const {
  return read_whole<int32_t>(*this, name, shape);
}

std::vector<std::string> File::list(const std::string& group, H5O_type_t type) const {
  Id g = open_group(group);
  struct Listing {
    H5O_type_t type;
    std::vector<std::string> names;
    bool failed = false;
  } listing{type, {}};
  auto visit = [](hid_t loc, const char* name, const H5L_info_t*, void* data) -> herr_t {
    auto* l = static_cast<Listing*>(data);
    H5O_info_t info;
    if (H5Oget_info_by_name(loc, name, &info, H5P_DEFAULT) < 0) {
      l->failed = true;
      return -1;
    }
    if (info.type == l->type) l->names.emplace_back(name);
    return 0;
  };
  if (H5Literate(g.get(), H5_INDEX_NAME, H5_ITER_INC, nullptr, visit, &listing) < 0 || listing.failed)
    where_.fail_hdf5("cannot list group '" + group + "'");
  std::sort(listing.names.begin(), listing.names.end());
  return listing.names;
}

std::vector<std::string> File::dataset_names(const std::string& group) const { return list(group, H5O_TYPE_DATASET); }
std::vector<std::string> File::group_names(const std::string& group) const { return list(group, H5O_TYPE_GROUP); }

}  // namespace raygate::dataset::h5
