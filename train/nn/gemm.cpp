#include "train/nn/gemm.hpp"

#include <cblas.h>

#include <Eigen/Core>
#include <algorithm>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <type_traits>

extern "C" void openblas_set_num_threads(int threads);  // OpenBLAS's own, not in cblas.h

namespace raygate::train::nn {

namespace {
template <class T>
using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class T>
using View = Eigen::Map<const Matrix<T>, 0, Eigen::OuterStride<>>;
template <class T>
using MutableView = Eigen::Map<Matrix<T>, 0, Eigen::OuterStride<>>;

// No Eigen product starts its own threads (callers split the work), from the first call on.
[[maybe_unused]] const bool eigen_single_threaded = (Eigen::setNbThreads(1), true);

// Below Eigen's EIGEN_GEMM_TO_COEFFBASED_THRESHOLD (20) Eigen goes coefficient-wise: do it here.
constexpr int kTiny = 20;

template <class T>
void gemm_loops(bool trans_a, bool trans_b, int m, int n, int k, const T* a, int lda, const T* b, int ldb, T* c,
                int ldc, bool accumulate) {
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j) {
      T sum(0);
      for (int p = 0; p < k; ++p)
        sum += (trans_a ? a[static_cast<long>(p) * lda + i] : a[static_cast<long>(i) * lda + p]) *
               (trans_b ? b[static_cast<long>(j) * ldb + p] : b[static_cast<long>(p) * ldb + j]);
      T& out = c[static_cast<long>(i) * ldc + j];
      out = accumulate ? out + sum : sum;
    }
}

template <class T>
void gemm_eigen(bool trans_a, bool trans_b, int m, int n, int k, const T* a, int lda, const T* b, int ldb, T* c,
                int ldc, bool accumulate) {
  MutableView<T> C(c, m, n, Eigen::OuterStride<>(ldc));
  const View<T> A(a, trans_a ? k : m, trans_a ? m : k, Eigen::OuterStride<>(lda));
  const View<T> B(b, trans_b ? n : k, trans_b ? k : n, Eigen::OuterStride<>(ldb));
  // Four spelled-out cases: each is one Eigen GEMM (or GEMV when n == 1) without temporaries.
  if (!accumulate) C.setZero();
  if (!trans_a && !trans_b) C.noalias() += A * B;
  else if (trans_a && !trans_b) C.noalias() += A.transpose() * B;
  else if (!trans_a && trans_b) C.noalias() += A * B.transpose();
  else C.noalias() += A.transpose() * B.transpose();
}

// BLAS wants every stride at least its row's length. An overlapping view (stride < row) is
// split along that row into pieces no longer than the stride, each a plain BLAS product.
template <class T>
void gemm_openblas(bool trans_a, bool trans_b, int m, int n, int k, const T* a, int lda, const T* b, int ldb, T* c,
                   int ldc, bool accumulate) {
  const int a_rows = trans_a ? k : m, a_cols = trans_a ? m : k;
  const int b_rows = trans_b ? n : k, b_cols = trans_b ? k : n;
  if (a_rows == 1) lda = std::max(lda, a_cols);  // a single row's stride is never read
  if (b_rows == 1) ldb = std::max(ldb, b_cols);
  if (m == 1) ldc = std::max(ldc, n);
  if (lda < 1 || ldb < 1 || ldc < n) throw std::logic_error("gemm: a stride below 1, or rows of C that overlap");
  if (lda < a_cols || ldb < b_cols) {
    // Split k where an operand overlaps along k, else m (A^T's rows) or n (B's rows).
    const bool a_splits = lda < a_cols;
    const int piece = a_splits ? lda : ldb;
    const bool along_k = a_splits ? !trans_a : trans_b;
    const int length = along_k ? k : (a_splits ? m : n);
    for (int p0 = 0; p0 < length; p0 += piece) {
      const int p = std::min(piece, length - p0);
      if (along_k)
        gemm_openblas(trans_a, trans_b, m, n, p, trans_a ? a + static_cast<long>(p0) * lda : a + p0, lda,
                      trans_b ? b + p0 : b + static_cast<long>(p0) * ldb, ldb, c, ldc, accumulate || p0 > 0);
      else if (a_splits)  // A^T's columns p0.. are C's rows p0..
        gemm_openblas(trans_a, trans_b, p, n, k, a + p0, lda, b, ldb, c + static_cast<long>(p0) * ldc, ldc,
                      accumulate);
      else  // B's columns p0.. are C's columns p0..
        gemm_openblas(trans_a, trans_b, m, p, k, a, lda, b + p0, ldb, c + p0, ldc, accumulate);
    }
    return;
  }
  const auto ta = trans_a ? CblasTrans : CblasNoTrans, tb = trans_b ? CblasTrans : CblasNoTrans;
  if constexpr (std::is_same_v<T, float>)
    cblas_sgemm(CblasRowMajor, ta, tb, m, n, k, 1.0f, a, lda, b, ldb, accumulate ? 1.0f : 0.0f, c, ldc);
  else
    cblas_dgemm(CblasRowMajor, ta, tb, m, n, k, 1.0, a, lda, b, ldb, accumulate ? 1.0 : 0.0, c, ldc);
}

GemmBackend choose_backend() {
  if (const char* forced = std::getenv("RAYGATE_GEMM")) {
    const std::string name = forced;
    if (name == "eigen") return GemmBackend::eigen;
    if (name == "openblas") return GemmBackend::openblas;
    throw std::invalid_argument("RAYGATE_GEMM must be eigen or openblas, not '" + name + "'");
  }
#if defined(__AVX512F__)
  return GemmBackend::eigen;
#else
  return GemmBackend::openblas;
#endif
}
}  // namespace

GemmBackend gemm_backend() {
  static const GemmBackend backend = choose_backend();
  return backend;
}

const char* gemm_backend_name(GemmBackend backend) { return backend == GemmBackend::eigen ? "eigen" : "openblas"; }

template <class T>
void gemm_with(GemmBackend backend, bool trans_a, bool trans_b, int m, int n, int k, const T* a, int lda, const T* b,
               int ldb, T* c, int ldc, bool accumulate) {
  if (m <= 0 || n <= 0) return;
  if (k <= 0 || m + n + k < kTiny) return gemm_loops(trans_a, trans_b, m, n, k, a, lda, b, ldb, c, ldc, accumulate);
  if (backend == GemmBackend::openblas) {
    // Callers split the work across threads; OpenBLAS's own threads would compete with them.
    [[maybe_unused]] static const bool single_threaded = (openblas_set_num_threads(1), true);
    gemm_openblas(trans_a, trans_b, m, n, k, a, lda, b, ldb, c, ldc, accumulate);
  } else {
    gemm_eigen(trans_a, trans_b, m, n, k, a, lda, b, ldb, c, ldc, accumulate);
  }
}

template <class T>
void gemm(bool trans_a, bool trans_b, int m, int n, int k, const T* a, int lda, const T* b, int ldb, T* c, int ldc,
          bool accumulate) {
  gemm_with(gemm_backend(), trans_a, trans_b, m, n, k, a, lda, b, ldb, c, ldc, accumulate);
}

#define RAYGATE_GEMM_INSTANCES(T)                                                                       \
  template void gemm<T>(bool, bool, int, int, int, const T*, int, const T*, int, T*, int, bool);       \
  template void gemm_with<T>(GemmBackend, bool, bool, int, int, int, const T*, int, const T*, int, T*, \
                             int, bool);
RAYGATE_GEMM_INSTANCES(float)
RAYGATE_GEMM_INSTANCES(double)

}  // namespace raygate::train::nn
