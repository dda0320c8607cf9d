#pragma once
// Concatenation per row: a [B, Na] and b [B, Nb] -> y [B, Na + Nb] (the Concat baseline's
// image features followed by the instruction vector).
#include <algorithm>
#include <cstddef>

namespace raygate::train::nn {

struct Concat {
  template <class T>
  static void forward(const T* a, int na, const T* b, int nb, T* y, int batch) {
    for (int r = 0; r < batch; ++r) {
      std::copy(a + static_cast<size_t>(r) * na, a + static_cast<size_t>(r + 1) * na, y + static_cast<size_t>(r) * (na + nb));
      std::copy(b + static_cast<size_t>(r) * nb, b + static_cast<size_t>(r + 1) * nb, y + static_cast<size_t>(r) * (na + nb) + na);
    }
  }
  // da += dy[:, :Na], db += dy[:, Na:]; either may be null (not needed).
  template <class T>
  static void backward(const T* dy, T* da, int na, T* db, int nb, int batch) {
    for (int r = 0; r < batch; ++r) {
      const T* row = dy + static_cast<size_t>(r) * (na + nb);
      if (da) for (int i = 0; i < na; ++i) da[static_cast<size_t>(r) * na + i] += row[i];
      if (db) for (int i = 0; i < nb; ++i) db[static_cast<size_t>(r) * nb + i] += row[na + i];
    }
  }
};

}  // namespace raygate::train::nn
