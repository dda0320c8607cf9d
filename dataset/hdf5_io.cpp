#include "dataset/hdf5_io.hpp"

#include <algorithm>
#include <cstdio>

namespace raygate::dataset::h5 {
namespace {

// Chunks of the small arrays: about 1 MiB of rows.
constexpr size_t kChunkBytes = size_t(1) << 20;
constexpr unsigned kDeflateLevel = 4;  // small arrays only; frames are compressed by us

std::string one_line(std::string s) {
  std::replace(s.begin(), s.end(), '\n', ' ');
  while (!s.empty() && (s.back() == ' ' || s.back() == '.')) s.pop_back();
  return s;
}

herr_t deepest(unsigned /*n*/, const H5E_error2_t* err, void* data) {
  if (err && err->desc) *static_cast<std::string*>(data) = err->desc;
  return 0;
}

bool type_matches(hid_t type, Dtype want) {
  const H5T_class_t cls = H5Tget_class(type);
  const size_t size = H5Tget_size(type);
  switch (want) {
    case Dtype::U8: return cls == H5T_INTEGER && size == 1 && H5Tget_sign(type) == H5T_SGN_NONE;
    case Dtype::U16: return cls == H5T_INTEGER && size == 2 && H5Tget_sign(type) == H5T_SGN_NONE;
    case Dtype::U32: return cls == H5T_INTEGER && size == 4 && H5Tget_sign(type) == H5T_SGN_NONE;
    case Dtype::U64: return cls == H5T_INTEGER && size == 8 && H5Tget_sign(type) == H5T_SGN_NONE;
    case Dtype::I32: return cls == H5T_INTEGER && size == 4 && H5Tget_sign(type) == H5T_SGN_2;
    case Dtype::I64: return cls == H5T_INTEGER && size == 8 && H5Tget_sign(type) == H5T_SGN_2;
    case Dtype::F32: return cls == H5T_FLOAT && size == 4;
    case Dtype::String: return cls == H5T_STRING && H5Tis_variable_str(type) == 0;
  }
  return false;
}

std::string shape_string(const std::vector<hsize_t>& dims) {
  std::string s = "[";
  for (size_t i = 0; i < dims.size(); ++i) s += (i ? "," : "") + std::to_string(dims[i]);
  return s + "]";
}

std::string shape_string(const std::vector<int64_t>& dims) {
  std::string s = "[";
  for (size_t i = 0; i < dims.size(); ++i) s += (i ? "," : "") + (dims[i] < 0 ? std::string("L") : std::to_string(dims[i]));
  return s + "]";
}

// Creation properties for an array of dims: chunked + deflate when compressed (contiguous
// when empty or a scalar).
Id array_creation(const std::vector<hsize_t>& dims, size_t element_bytes, Storage storage, const Where& w) {
  Id dcpl = w.check(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "cannot create dataset properties");
  if (storage == Storage::Contiguous) return dcpl;
  w.check(H5Pset_obj_track_times(dcpl.get(), false), "cannot turn off timestamps");
  const bool empty = dims.empty() || std::any_of(dims.begin(), dims.end(), [](hsize_t d) { return d == 0; });
  if (empty) return dcpl;
  size_t row_bytes = element_bytes;
  for (size_t i = 1; i < dims.size(); ++i) row_bytes *= dims[i];
  std::vector<hsize_t> chunk = dims;
  chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(dims[0], kChunkBytes / std::max<size_t>(1, row_bytes)));
  w.check(H5Pset_chunk(dcpl.get(), int(chunk.size()), chunk.data()), "cannot set chunking");
  w.check(H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER), "cannot set fill time");
  if (element_bytes > 1) w.check(H5Pset_shuffle(dcpl.get()), "cannot set the shuffle filter");
  w.check(H5Pset_deflate(dcpl.get(), kDeflateLevel), "cannot set the deflate filter");
  return dcpl;
}

// A dataspace of dims; a scalar when dims is empty.
Id dataspace(const std::vector<hsize_t>& dims, const std::string& name, const Where& w) {
  return w.check(dims.empty() ? H5Screate(H5S_SCALAR) : H5Screate_simple(int(dims.size()), dims.data(), nullptr),
                 H5Sclose, "cannot create the dataspace of " + name);
}

Id open_attribute(hid_t obj, const std::string& name, const Where& w) {
  const htri_t exists = H5Aexists(obj, name.c_str());
  if (exists == 0) w.fail("attribute '" + name + "' is missing");
  if (exists < 0) w.fail_hdf5("cannot look up attribute '" + name + "'");
  Id attr = w.check(H5Aopen(obj, name.c_str(), H5P_DEFAULT), H5Aclose, "cannot open attribute '" + name + "'");
  Id space = w.check(H5Aget_space(attr.get()), H5Sclose, "cannot read attribute '" + name + "'");
  if (H5Sget_simple_extent_npoints(space.get()) != 1) w.fail("attribute '" + name + "' is not a single value");
  return attr;
}

// Reads an integer attribute of any integer type into `out`, converted to `memory`.
void read_integer_attribute(hid_t obj, const std::string& name, hid_t memory, void* out, const Where& w) {
  Id attr = open_attribute(obj, name, w);
  Id type = w.check(H5Aget_type(attr.get()), H5Tclose, "cannot read attribute '" + name + "'");
  if (H5Tget_class(type.get()) != H5T_INTEGER)
    w.fail("attribute '" + name + "' has type " + describe_type(type.get()) + ", expected an integer");
  w.check(H5Aread(attr.get(), memory, out), "cannot read attribute '" + name + "'");
}

}  // namespace

void quiet() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

std::string last_error() {
  std::string desc;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, deepest, &desc);
  H5Eclear2(H5E_DEFAULT);
  // I/O failures carry errno's text inside a long record with a timestamp: keep the text.
  const std::string key = "error message = '";
  const size_t at = desc.find(key);
  if (at != std::string::npos) {
    const size_t end = desc.find('\'', at + key.size());
    const size_t colon = desc.find(':');
    desc = desc.substr(0, colon) + ": " + desc.substr(at + key.size(), end - at - key.size());
  }
  // "truncated file: eof = 100, sblock->base_addr = 0, stored_eof = 5000" -> "truncated file: 100 of 5000 bytes"
  unsigned long long eof = 0, base = 0, stored = 0;
  if (std::sscanf(desc.c_str(), "truncated file: eof = %llu, sblock->base_addr = %llu, stored_eof = %llu", &eof, &base,
                  &stored) == 3)
    desc = "truncated file: " + std::to_string(eof) + " of " + std::to_string(stored) + " bytes";
  return one_line(desc);
}

void Where::fail(const std::string& what) const {
  H5Eclear2(H5E_DEFAULT);
  throw DatasetError(file + ": " + what);
}

void Where::fail_hdf5(const std::string& what) const {
  const std::string reason = last_error();
  throw DatasetError(file + ": " + what + (reason.empty() ? "" : " (" + reason + ")"));
}

const char* to_string(Dtype t) {
  switch (t) {
    case Dtype::U8: return "uint8";
    case Dtype::U16: return "uint16";
    case Dtype::U32: return "uint32";
    case Dtype::U64: return "uint64";
    case Dtype::I32: return "int32";
    case Dtype::I64: return "int64";
    case Dtype::F32: return "float32";
    case Dtype::String: return "fixed-length string";
  }
  return "?";
}

hid_t file_type(Dtype t) {
  switch (t) {
    case Dtype::U8: return H5T_STD_U8LE;
    case Dtype::U16: return H5T_STD_U16LE;
    case Dtype::U32: return H5T_STD_U32LE;
    case Dtype::U64: return H5T_STD_U64LE;
    case Dtype::I32: return H5T_STD_I32LE;
    case Dtype::I64: return H5T_STD_I64LE;
    case Dtype::F32: return H5T_IEEE_F32LE;
    case Dtype::String: break;
  }
  return H5I_INVALID_HID;
}

hid_t memory_type(Dtype t) {
  switch (t) {
    case Dtype::U8: return H5T_NATIVE_UINT8;
    case Dtype::U16: return H5T_NATIVE_UINT16;
    case Dtype::U32: return H5T_NATIVE_UINT32;
    case Dtype::U64: return H5T_NATIVE_UINT64;
    case Dtype::I32: return H5T_NATIVE_INT32;
    case Dtype::I64: return H5T_NATIVE_INT64;
    case Dtype::F32: return H5T_NATIVE_FLOAT;
    case Dtype::String: break;
  }
  return H5I_INVALID_HID;
}

std::string describe_type(hid_t type) {
  const size_t bits = H5Tget_size(type) * 8;
  switch (H5Tget_class(type)) {
    case H5T_INTEGER: return (H5Tget_sign(type) == H5T_SGN_NONE ? "uint" : "int") + std::to_string(bits);
    case H5T_FLOAT: return "float" + std::to_string(bits);
    case H5T_STRING: return H5Tis_variable_str(type) > 0 ? "variable-length string" : "fixed-length string";
    case H5T_COMPOUND: return "compound";
    case H5T_ENUM: return "enum";
    case H5T_ARRAY: return "array";
    case H5T_VLEN: return "variable-length sequence";
    case H5T_OPAQUE: return "opaque";
    case H5T_BITFIELD: return "bitfield";
    case H5T_REFERENCE: return "reference";
    default: return "unknown type";
  }
}

Id group_creation(const Where& w) {
  Id gcpl = w.check(H5Pcreate(H5P_GROUP_CREATE), H5Pclose, "cannot create group properties");
  w.check(H5Pset_obj_track_times(gcpl.get(), false), "cannot turn off timestamps");
  w.check(H5Pset_link_phase_change(gcpl.get(), 64, 48), "cannot set link storage");
  w.check(H5Pset_attr_phase_change(gcpl.get(), 32, 24), "cannot set attribute storage");
  return gcpl;
}

Id intermediate_groups(const Where& w) {
  Id lcpl = w.check(H5Pcreate(H5P_LINK_CREATE), H5Pclose, "cannot create link properties");
  w.check(H5Pset_create_intermediate_group(lcpl.get(), 1), "cannot set intermediate group creation");
  return lcpl;
}

void write_array(hid_t parent, const std::string& name, Dtype type, const std::vector<hsize_t>& dims,
                 const void* data, const Where& w, Storage storage) {
  Id space = dataspace(dims, name, w);
  Id dcpl = array_creation(dims, H5Tget_size(file_type(type)), storage, w);
  Id lcpl = intermediate_groups(w);
  Id dset = w.check(H5Dcreate2(parent, name.c_str(), file_type(type), space.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT),
                    H5Dclose, "cannot create dataset " + name);
  if (H5Sget_simple_extent_npoints(space.get()) > 0)
    w.check(H5Dwrite(dset.get(), memory_type(type), H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "cannot write " + name);
  w.check(dset.close(), "cannot close " + name);
}

std::vector<uint8_t> write_strings(hid_t parent, const std::string& name, const std::vector<std::string>& values,
                                   const Where& w) {
  size_t width = 1;
  for (const auto& v : values) {
    for (unsigned char c : v)
      if (c < 0x20 || c > 0x7e) w.fail("string '" + v + "' for " + name + " is not printable ASCII");
    width = std::max(width, v.size());
  }
  std::vector<uint8_t> bytes(values.size() * width, 0);
  for (size_t i = 0; i < values.size(); ++i) std::copy(values[i].begin(), values[i].end(), bytes.begin() + i * width);
  Id type = w.check(H5Tcopy(H5T_C_S1), H5Tclose, "cannot create a string type");
  w.check(H5Tset_size(type.get(), width), "cannot size a string type");
  w.check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), "cannot pad a string type");
  w.check(H5Tset_cset(type.get(), H5T_CSET_ASCII), "cannot set a string type's character set");
  const std::vector<hsize_t> dims{values.size()};
  Id space = w.check(H5Screate_simple(1, dims.data(), nullptr), H5Sclose, "cannot create the dataspace of " + name);
  Id dcpl = array_creation(dims, width, Storage::Compressed, w);
  Id dset = w.check(H5Dcreate2(parent, name.c_str(), type.get(), space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                    H5Dclose, "cannot create dataset " + name);
  if (!values.empty())
    w.check(H5Dwrite(dset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()), "cannot write " + name);
  w.check(dset.close(), "cannot close " + name);
  return bytes;
}

Id open_dataset(hid_t file, const std::string& path, const Where& w, hid_t access) {
  // Check each link on the way, so a missing group reads as what it is.
  for (size_t at = path.find('/'); ; at = path.find('/', at + 1)) {
    const std::string prefix = path.substr(0, at);
    const htri_t exists = H5Lexists(file, prefix.c_str(), H5P_DEFAULT);
    if (exists < 0) w.fail_hdf5("cannot look up /" + prefix);
    if (exists == 0) w.fail("missing " + std::string(at == std::string::npos ? "dataset" : "group") + " /" + prefix);
    if (at == std::string::npos) break;
  }
  {
    Id obj = w.check(H5Oopen(file, path.c_str(), H5P_DEFAULT), H5Oclose, "cannot open /" + path);
    if (H5Iget_type(obj.get()) != H5I_DATASET) w.fail("/" + path + " is not a dataset");
  }
  return w.check(H5Dopen2(file, path.c_str(), access), H5Dclose, "cannot open /" + path);
}

std::vector<hsize_t> check_shape(hid_t dset, const std::string& path, const std::vector<int64_t>& dims,
                                 const Where& w) {
  Id space = w.check(H5Dget_space(dset), H5Sclose, "cannot read the shape of /" + path);
  if (H5Sget_simple_extent_type(space.get()) != H5S_SIMPLE) w.fail("/" + path + " is not an array");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) w.fail_hdf5("cannot read the shape of /" + path);
  std::vector<hsize_t> got(rank);
  H5Sget_simple_extent_dims(space.get(), got.data(), nullptr);
  bool ok = size_t(rank) == dims.size();
  for (size_t i = 0; ok && i < dims.size(); ++i) ok = dims[i] < 0 || got[i] == hsize_t(dims[i]);
  if (!ok) w.fail("/" + path + " has shape " + shape_string(got) + ", expected " + shape_string(dims));
  return got;
}

void read_array(hid_t dset, const std::string& path, Dtype type, size_t count, void* out, const Where& w) {
  Id ftype = w.check(H5Dget_type(dset), H5Tclose, "cannot read the type of /" + path);
  if (!type_matches(ftype.get(), type))
    w.fail("/" + path + " has type " + describe_type(ftype.get()) + ", expected " + to_string(type));
  if (count == 0) return;
  w.check(H5Dread(dset, memory_type(type), H5S_ALL, H5S_ALL, H5P_DEFAULT, out), "cannot read /" + path);
}

std::vector<uint8_t> read_string_bytes(hid_t dset, const std::string& path, size_t rows, size_t* width,
                                       const Where& w) {
  Id ftype = w.check(H5Dget_type(dset), H5Tclose, "cannot read the type of /" + path);
  if (!type_matches(ftype.get(), Dtype::String))
    w.fail("/" + path + " has type " + describe_type(ftype.get()) + ", expected fixed-length string");
  *width = H5Tget_size(ftype.get());
  if (*width == 0 || *width > 65536) w.fail("/" + path + " has strings of width " + std::to_string(*width));
  Id mtype = w.check(H5Tcopy(H5T_C_S1), H5Tclose, "cannot create a string type");
  w.check(H5Tset_size(mtype.get(), *width), "cannot size a string type");
  w.check(H5Tset_strpad(mtype.get(), H5T_STR_NULLPAD), "cannot pad a string type");
  std::vector<uint8_t> bytes(rows * *width);
  if (rows) w.check(H5Dread(dset, mtype.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()), "cannot read /" + path);
  return bytes;
}

std::vector<std::string> split_strings(const std::vector<uint8_t>& bytes, size_t rows, size_t width) {
  std::vector<std::string> out(rows);
  for (size_t i = 0; i < rows; ++i) {
    const char* s = reinterpret_cast<const char*>(bytes.data() + i * width);
    out[i].assign(s, std::find(s, s + width, '\0'));
  }
  return out;
}

void write_attribute(hid_t obj, const std::string& name, int64_t value, Dtype type, const Where& w) {
  Id space = w.check(H5Screate(H5S_SCALAR), H5Sclose, "cannot create a dataspace");
  Id attr = w.check(H5Acreate2(obj, name.c_str(), file_type(type), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                    "cannot create attribute '" + name + "'");
  w.check(H5Awrite(attr.get(), H5T_NATIVE_INT64, &value), "cannot write attribute '" + name + "'");
}

void write_attribute(hid_t obj, const std::string& name, uint64_t value, const Where& w) {
  Id space = w.check(H5Screate(H5S_SCALAR), H5Sclose, "cannot create a dataspace");
  Id attr = w.check(H5Acreate2(obj, name.c_str(), H5T_STD_U64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                    "cannot create attribute '" + name + "'");
  w.check(H5Awrite(attr.get(), H5T_NATIVE_UINT64, &value), "cannot write attribute '" + name + "'");
}

void write_attribute(hid_t obj, const std::string& name, const std::string& value, const Where& w, Text text) {
  Id type = w.check(H5Tcopy(H5T_C_S1), H5Tclose, "cannot create a string type");
  if (text == Text::Variable) {
    w.check(H5Tset_size(type.get(), H5T_VARIABLE), "cannot size a string type");
    w.check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "cannot set a string type's character set");
    Id space = w.check(H5Screate(H5S_SCALAR), H5Sclose, "cannot create a dataspace");
    Id attr = w.check(H5Acreate2(obj, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                      "cannot create attribute '" + name + "'");
    const char* p = value.c_str();
    w.check(H5Awrite(attr.get(), type.get(), &p), "cannot write attribute '" + name + "'");
    return;
  }
  // Fixed length, so the text sits inside the object header and its checksum (a
  // variable-length string would live in the unchecksummed global heap).
  w.check(H5Tset_size(type.get(), std::max<size_t>(1, value.size())), "cannot size a string type");
  w.check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), "cannot pad a string type");
  w.check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "cannot set a string type's character set");
  Id space = w.check(H5Screate(H5S_SCALAR), H5Sclose, "cannot create a dataspace");
  Id attr = w.check(H5Acreate2(obj, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                    "cannot create attribute '" + name + "'");
  std::string padded = value;
  padded.resize(std::max<size_t>(1, value.size()), '\0');
  w.check(H5Awrite(attr.get(), type.get(), padded.data()), "cannot write attribute '" + name + "'");
}

bool has_attribute(hid_t obj, const std::string& name, const Where& w) {
  const htri_t exists = H5Aexists(obj, name.c_str());
  if (exists < 0) w.fail_hdf5("cannot read the attributes");
  return exists > 0;
}

int64_t read_int_attribute(hid_t obj, const std::string& name, const Where& w) {
  int64_t value = 0;
  read_integer_attribute(obj, name, H5T_NATIVE_INT64, &value, w);
  return value;
}

uint64_t read_uint64_attribute(hid_t obj, const std::string& name, const Where& w) {
  uint64_t value = 0;
  read_integer_attribute(obj, name, H5T_NATIVE_UINT64, &value, w);
  return value;
}

std::string read_string_attribute(hid_t obj, const std::string& name, const Where& w) {
  Id attr = open_attribute(obj, name, w);
  Id type = w.check(H5Aget_type(attr.get()), H5Tclose, "cannot read attribute '" + name + "'");
  if (H5Tget_class(type.get()) != H5T_STRING)
    w.fail("attribute '" + name + "' has type " + describe_type(type.get()) + ", expected a string");
  if (H5Tis_variable_str(type.get()) > 0) {  // e.g. set from h5py
    Id mtype = w.check(H5Tcopy(H5T_C_S1), H5Tclose, "cannot create a string type");
    w.check(H5Tset_size(mtype.get(), H5T_VARIABLE), "cannot size a string type");
    w.check(H5Tset_cset(mtype.get(), H5Tget_cset(type.get())), "cannot set a string type's character set");
    char* text = nullptr;
    w.check(H5Aread(attr.get(), mtype.get(), &text), "cannot read attribute '" + name + "'");
    std::string value = text ? text : "";
    H5free_memory(text);
    return value;
  }
  const size_t size = H5Tget_size(type.get());
  std::string value(size, '\0');
  w.check(H5Aread(attr.get(), type.get(), value.data()), "cannot read attribute '" + name + "'");
  value.resize(std::find(value.begin(), value.end(), '\0') - value.begin());
  return value;
}

}  // namespace raygate::dataset::h5
