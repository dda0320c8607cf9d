#include "train/hdf5_handle.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace raygate::train::h5 {

void Handle::reset() {
  if (id_ < 0) return;
  switch (H5Iget_type(id_)) {
    case H5I_FILE: H5Fclose(id_); break;
    case H5I_GROUP: H5Gclose(id_); break;
    case H5I_DATASET: H5Dclose(id_); break;
    case H5I_DATASPACE: H5Sclose(id_); break;
    case H5I_DATATYPE: H5Tclose(id_); break;
    case H5I_ATTR: H5Aclose(id_); break;
    case H5I_GENPROP_LST: H5Pclose(id_); break;
    default: break;
  }
  id_ = -1;
}

void silence_errors() {
  // Debian's HDF5 is built thread-safe, with one error stack per thread: silence each.
  thread_local bool silenced = false;
  if (!silenced) H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  silenced = true;
}

void File::fail(const std::string& what) const { throw std::runtime_error(path_ + ": " + what); }

File File::create(const std::string& path) {
  silence_errors();
  File f;
  f.path_ = path;
  f.file_ = Handle(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
  if (!f.file_.valid()) f.fail("cannot create HDF5 file");
  return f;
}

File File::open_read(const std::string& path) {
  silence_errors();
  File f;
  f.path_ = path;
  if (access(path.c_str(), R_OK) != 0) f.fail(std::string("cannot open: ") + std::strerror(errno));
  if (H5Fis_hdf5(path.c_str()) <= 0) f.fail("not an HDF5 file");
  f.file_ = Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!f.file_.valid()) f.fail("cannot open HDF5 file (truncated or corrupt?)");
  return f;
}

void File::close() {
  if (!file_.valid()) return;
  if (H5Fflush(file_.get(), H5F_SCOPE_LOCAL) < 0) fail("cannot flush (disk full?)");
  // H5Fclose's result is what tells about late write errors, so close by hand.
  if (H5Fclose(file_.release()) < 0) fail("cannot close (disk full?)");
}


void File::write_string_attr(hid_t obj, const std::string& name, const std::string& value) const {
  // Variable-length UTF-8: h5py reads it as str, not bytes.
  Handle type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type.get(), H5T_VARIABLE);
  H5Tset_cset(type.get(), H5T_CSET_UTF8);
  Handle space(H5Screate(H5S_SCALAR));
  Handle attr(H5Acreate2(obj, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT));
  if (!attr.valid()) fail("cannot create attribute " + name);
  const char* p = value.c_str();
  if (H5Awrite(attr.get(), type.get(), &p) < 0) fail("cannot write attribute " + name);
}

void File::write_int_attr(hid_t obj, const std::string& name, int64_t value) const {
  Handle space(H5Screate(H5S_SCALAR));
  Handle attr(H5Acreate2(obj, name.c_str(), H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT));
  if (!attr.valid() || H5Awrite(attr.get(), H5T_NATIVE_INT64, &value) < 0)
    fail("cannot write attribute " + name);
}

void File::write_uint64_attr(hid_t obj, const std::string& name, uint64_t value) const {
  Handle space(H5Screate(H5S_SCALAR));
  Handle attr(H5Acreate2(obj, name.c_str(), H5T_STD_U64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT));
  if (!attr.valid() || H5Awrite(attr.get(), H5T_NATIVE_UINT64, &value) < 0)
    fail("cannot write attribute " + name);
}

bool File::has_attr(hid_t obj, const std::string& name) const {
  return H5Aexists(obj, name.c_str()) > 0;
}

std::string File::read_string_attr(hid_t obj, const std::string& name) const {
  if (!has_attr(obj, name)) fail("missing attribute '" + name + "'");
  Handle attr(H5Aopen(obj, name.c_str(), H5P_DEFAULT));
  Handle type(H5Aget_type(attr.get()));
  if (!attr.valid() || !type.valid() || H5Tget_class(type.get()) != H5T_STRING)
    fail("attribute '" + name + "' is not a string");
  if (H5Tis_variable_str(type.get()) > 0) {  // written by h5py, say
    Handle mem = Handle(H5Tcopy(H5T_C_S1));
    H5Tset_size(mem.get(), H5T_VARIABLE);
    H5Tset_cset(mem.get(), H5Tget_cset(type.get()));
    char* p = nullptr;
    if (H5Aread(attr.get(), mem.get(), &p) < 0 || p == nullptr) fail("cannot read attribute '" + name + "'");
    std::string s(p);
    H5free_memory(p);
    return s;
  }
  const size_t size = H5Tget_size(type.get());
  std::string s(size, '\0');
  if (H5Aread(attr.get(), type.get(), s.data()) < 0) fail("cannot read attribute '" + name + "'");
  s.resize(std::strlen(s.c_str()));  // drop null padding
  return s;
}

int64_t File::read_int_attr(hid_t obj, const std::string& name) const {
  if (!has_attr(obj, name)) fail("missing attribute '" + name + "'");
  Handle attr(H5Aopen(obj, name.c_str(), H5P_DEFAULT));
  Handle type(H5Aget_type(attr.get()));
  if (!attr.valid() || H5Tget_class(type.get()) != H5T_INTEGER) fail("attribute '" + name + "' is not an integer");
  int64_t v = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_INT64, &v) < 0) fail("cannot read attribute '" + name + "'");
  return v;
}

uint64_t File::read_uint64_attr(hid_t obj, const std::string& name) const {
  if (!has_attr(obj, name)) fail("missing attribute '" + name + "'");
  Handle attr(H5Aopen(obj, name.c_str(), H5P_DEFAULT));
  Handle type(H5Aget_type(attr.get()));
  if (!attr.valid() || H5Tget_class(type.get()) != H5T_INTEGER) fail("attribute '" + name + "' is not an integer");
  uint64_t v = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_UINT64, &v) < 0) fail("cannot read attribute '" + name + "'");
  return v;
}

namespace {

void write_dataset(const File& f, const std::string& name, const std::vector<uint64_t>& shape,
                    hid_t file_type, hid_t mem_type, const void* data) {
  std::vector<hsize_t> dims(shape.begin(), shape.end());
  Handle space(dims.empty() ? H5Screate(H5S_SCALAR) : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
  Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  hid_t ds = H5Dcreate2(f.id(), name.c_str(), file_type, space.get(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT);
  if (ds < 0) f.fail("cannot create dataset " + name);
  Handle owned(ds);
  size_t n = 1;
  for (auto d : shape) n *= d;
  if (n > 0 && H5Dwrite(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    f.fail("cannot write dataset " + name + " (disk full?)");
}

}  // namespace

void File::write_float(const std::string& name, const std::vector<uint64_t>& shape, const float* data) const {
  write_dataset(*this, name, shape, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, data);
}

void File::write_int32(const std::string& name, const std::vector<uint64_t>& shape, const int32_t* data) const {
  write_dataset(*this, name, shape, H5T_STD_I32LE, H5T_NATIVE_INT32, data);
}

namespace {

void create_rows(const File& f, const std::string& name, const std::vector<uint64_t>& shape, hid_t file_type) {
  if (shape.empty()) f.fail("row dataset " + name + " needs at least one dimension");
  std::vector<hsize_t> dims(shape.begin(), shape.end());
  Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
  if (dims[0] > 0) {
    std::vector<hsize_t> chunk = dims;
    hsize_t row = 1;
    for (size_t i = 1; i < dims.size(); ++i) row *= dims[i];
    chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(dims[0], std::max<hsize_t>(1, 16384 / std::max<hsize_t>(row, 1))));
    H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
    H5Pset_deflate(dcpl.get(), 4);
  }
  Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  Handle ds(H5Dcreate2(f.id(), name.c_str(), file_type, space.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT));
  if (!ds.valid()) f.fail("cannot create dataset " + name);
}

void write_rows(const File& f, const std::string& name, uint64_t first, uint64_t rows, hid_t mem_type, const void* data) {
  if (rows == 0) return;
  Handle ds(H5Dopen2(f.id(), name.c_str(), H5P_DEFAULT));
  if (!ds.valid()) f.fail("missing dataset " + name);
  Handle space(H5Dget_space(ds.get()));
  const int rank = H5Sget_simple_extent_ndims(space.get());
  std::vector<hsize_t> dims(rank), start(rank, 0), count(rank);
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  count = dims;
  start[0] = first;
  count[0] = rows;
  if (first + rows > dims[0]) f.fail("rows past the end of " + name);
  H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  Handle mem(H5Screate_simple(rank, count.data(), nullptr));
  if (H5Dwrite(ds.get(), mem_type, mem.get(), space.get(), H5P_DEFAULT, data) < 0)
    f.fail("cannot write dataset " + name + " (disk full?)");
}

}  // namespace

void File::create_float(const std::string& name, const std::vector<uint64_t>& shape) const {
  create_rows(*this, name, shape, H5T_IEEE_F32LE);
}
void File::create_int32(const std::string& name, const std::vector<uint64_t>& shape) const {
  create_rows(*this, name, shape, H5T_STD_I32LE);
}
void File::write_float_rows(const std::string& name, uint64_t first, uint64_t rows, const float* data) const {
  write_rows(*this, name, first, rows, H5T_NATIVE_FLOAT, data);
}
void File::write_int32_rows(const std::string& name, uint64_t first, uint64_t rows, const int32_t* data) const {
  write_rows(*this, name, first, rows, H5T_NATIVE_INT32, data);
}

bool File::exists(const std::string& name) const {
  // Check each path component, as H5Lexists requires.
  size_t pos = 0;
  while (true) {
    size_t next = name.find('/', pos);
    const std::string prefix = name.substr(0, next);
    if (!prefix.empty() && H5Lexists(file_.get(), prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (next == std::string::npos) return true;
    pos = next + 1;
  }
}

std::vector<uint64_t> File::shape_of(const std::string& name) const {
  if (!exists(name)) fail("missing dataset '" + name + "'");
  Handle ds(H5Dopen2(file_.get(), name.c_str(), H5P_DEFAULT));
  if (!ds.valid()) fail("'" + name + "' is not a dataset");
  Handle space(H5Dget_space(ds.get()));
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) fail("cannot read the shape of '" + name + "'");
  std::vector<hsize_t> dims(rank);
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  return std::vector<uint64_t>(dims.begin(), dims.end());
}

namespace {

template <class T>
std::vector<T> read_dataset(const File& f, const std::string& name, std::vector<uint64_t>* shape_out,
                            H5T_class_t want_class, hid_t mem_type, const char* what) {
  std::vector<uint64_t> shape = f.shape_of(name);
  Handle ds(H5Dopen2(f.id(), name.c_str(), H5P_DEFAULT));
  Handle type(H5Dget_type(ds.get()));
  // The exact stored type: HDF5 would convert float64 (or int64) silently on read.
  if (H5Tget_class(type.get()) != want_class || H5Tget_size(type.get()) != sizeof(T))
    f.fail("dataset '" + name + "' is not " + what);
  size_t n = 1;
  for (auto d : shape) n *= d;
  std::vector<T> out(n);
  if (n > 0 && H5Dread(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    f.fail("cannot read dataset '" + name + "' (corrupt?)");
  if (shape_out) *shape_out = shape;
  return out;
}

}  // namespace

std::vector<float> File::read_float(const std::string& name, std::vector<uint64_t>* shape) const {
  return read_dataset<float>(*this, name, shape, H5T_FLOAT, H5T_NATIVE_FLOAT, "float32");
}

std::vector<int32_t> File::read_int32(const std::string& name, std::vector<uint64_t>* shape) const {
  return read_dataset<int32_t>(*this, name, shape, H5T_INTEGER, H5T_NATIVE_INT32, "int32");
}

std::vector<std::string> File::list(const std::string& group, H5O_type_t type) const {
  Handle g(H5Gopen2(file_.get(), group.c_str(), H5P_DEFAULT));
  if (!g.valid()) fail("missing group '" + group + "'");
  struct Ctx {
    H5O_type_t type;
    std::vector<std::string> names;
  } ctx{type, {}};
  auto visit = [](hid_t loc, const char* name, const H5L_info_t*, void* data) -> herr_t {
    auto* c = static_cast<Ctx*>(data);
    H5O_info_t info;
    if (H5Oget_info_by_name(loc, name, &info, H5P_DEFAULT) >= 0 && info.type == c->type)
      c->names.emplace_back(name);
    return 0;
  };
  if (H5Literate(g.get(), H5_INDEX_NAME, H5_ITER_INC, nullptr, visit, &ctx) < 0)
    fail("cannot list group '" + group + "'");
  std::sort(ctx.names.begin(), ctx.names.end());
  return ctx.names;
}

std::vector<std::string> File::dataset_names(const std::string& group) const { return list(group, H5O_TYPE_DATASET); }
std::vector<std::string> File::group_names(const std::string& group) const { return list(group, H5O_TYPE_GROUP); }

std::string temporary_path(const std::string& final_path) {
  return final_path + ".tmp-" + std::to_string(getpid());
}

void fsync_file(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) throw std::runtime_error(path + ": cannot open to sync: " + std::strerror(errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) throw std::runtime_error(path + ": fsync failed: " + std::strerror(err));
}

void rename_over(const std::string& from, const std::string& to) {
  if (std::rename(from.c_str(), to.c_str()) != 0)
    throw std::runtime_error(to + ": cannot rename " + from + " into place: " + std::strerror(errno));
  const size_t slash = to.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : to.substr(0, slash));
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {  // best effort: some file systems refuse fsync on folders
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace raygate::train::h5
