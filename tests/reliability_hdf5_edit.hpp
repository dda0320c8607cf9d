#pragma once
// Shared by the reliability_* suites: damaging HDF5 files on purpose, with the HDF5 C API
// (the files stay valid HDF5; only what raygate's schema expects is broken), and finding
// where each dataset's bytes lie in the file, so a flip can be aimed at data or at metadata.
#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace raygate::reliability {

// Opens `path` read-write, runs `edit(file)`, closes; throws naming what failed.
template <typename Edit>
void edit_hdf5(const std::string& path, Edit edit) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error("cannot open " + path + " for editing");
  edit(f);
  if (H5Fclose(f) < 0) throw std::runtime_error("cannot close " + path + " after editing");
}

inline void delete_object(hid_t file, const std::string& name) {
  if (H5Ldelete(file, name.c_str(), H5P_DEFAULT) < 0) throw std::runtime_error("cannot delete " + name);
}

// Replaces (or creates) a contiguous dataset of `type` and `dims`, filled with `fill`.
inline void put_dataset(hid_t file, const std::string& name, hid_t type, const std::vector<hsize_t>& dims,
                        double fill = 0) {
  if (H5Lexists(file, name.c_str(), H5P_DEFAULT) > 0) delete_object(file, name);
  const hid_t space = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
  const hid_t d = H5Dcreate2(file, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (d < 0) throw std::runtime_error("cannot create " + name);
  hsize_t n = 1;
  for (hsize_t k : dims) n *= k;
  std::vector<double> values(n, fill);
  H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
  H5Dclose(d);
  H5Sclose(space);
}

inline void put_int_attribute(hid_t obj, const std::string& name, int64_t value) {
  if (H5Aexists(obj, name.c_str()) > 0) H5Adelete(obj, name.c_str());
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name.c_str(), H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) throw std::runtime_error("cannot create attribute " + name);
  H5Awrite(a, H5T_NATIVE_INT64, &value);
  H5Aclose(a);
  H5Sclose(space);
}

inline void put_string_attribute(hid_t obj, const std::string& name, const std::string& value) {
  if (H5Aexists(obj, name.c_str()) > 0) H5Adelete(obj, name.c_str());
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, std::max<size_t>(1, value.size()));
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) throw std::runtime_error("cannot create attribute " + name);
  H5Awrite(a, type, value.data());
  H5Aclose(a);
  H5Sclose(space);
  H5Tclose(type);
}

inline void delete_attribute(hid_t obj, const std::string& name) {
  if (H5Adelete(obj, name.c_str()) < 0) throw std::runtime_error("cannot delete attribute " + name);
}

// Where a piece of a dataset's data lies in the file.
struct ByteRange {
  std::string dataset;
  uint64_t offset = 0, size = 0;
  size_t chunk = 0;  // index among the dataset's chunks (0 for contiguous data)
};

// Every dataset's stored bytes: each chunk of a chunked dataset, or the contiguous block.
inline std::vector<ByteRange> data_ranges(const std::string& path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  std::vector<ByteRange> out;
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error("cannot open " + path);
  struct Ctx {
    std::vector<ByteRange>* out;
  } ctx{&out};
  auto visit = [](hid_t obj, const char* name, const H5O_info_t* info, void* data) -> herr_t {
    if (info->type != H5O_TYPE_DATASET || std::string(name) == ".") return 0;
    auto& ranges = *static_cast<Ctx*>(data)->out;
    const hid_t d = H5Dopen2(obj, name, H5P_DEFAULT);
    const hid_t dcpl = H5Dget_create_plist(d);
    if (H5Pget_layout(dcpl) == H5D_CHUNKED) {
      const hid_t space = H5Dget_space(d);
      hsize_t n = 0;
      H5Dget_num_chunks(d, space, &n);
      for (hsize_t i = 0; i < n; ++i) {
        hsize_t offset[8];
        unsigned mask = 0;
        haddr_t addr = 0;
        hsize_t size = 0;
        if (H5Dget_chunk_info(d, space, i, offset, &mask, &addr, &size) >= 0 && size > 0)
          ranges.push_back({name, uint64_t(addr), uint64_t(size), size_t(i)});
      }
      H5Sclose(space);
    } else {
      const haddr_t addr = H5Dget_offset(d);
      const hsize_t size = H5Dget_storage_size(d);
      if (addr != HADDR_UNDEF && size > 0) ranges.push_back({name, uint64_t(addr), uint64_t(size), 0});
    }
    H5Pclose(dcpl);
    H5Dclose(d);
    return 0;
  };
  H5Ovisit(f, H5_INDEX_NAME, H5_ITER_INC, visit, &ctx);
  H5Fclose(f);
  std::sort(out.begin(), out.end(), [](const ByteRange& a, const ByteRange& b) { return a.offset < b.offset; });
  return out;
}

inline std::vector<uint8_t> bytes_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

inline void put_bytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

// A copy of `from` at `to` with the byte at `offset` xor-ed with `mask`.
inline void flipped_copy(const std::string& from, const std::string& to, uint64_t offset, uint8_t mask = 0x10) {
  auto b = bytes_of(from);
  if (offset >= b.size()) throw std::runtime_error("flip past the end of " + from);
  b[offset] ^= mask;
  put_bytes(to, b);
}

}  // namespace raygate::reliability
