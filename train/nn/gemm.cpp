#include "train/nn/gemm.hpp"

#include <Eigen/Core>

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
}  // namespace

template <class T>
void gemm(bool trans_a, bool trans_b, int m, int n, int k, const T* a, int lda, const T* b, int ldb, T* c, int ldc,
          bool accumulate) {
  if (m <= 0 || n <= 0) return;
  if (k <= 0 || m + n + k < kTiny) {
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < n; ++j) {
        T sum(0);
        for (int p = 0; p < k; ++p)
          sum += (trans_a ? a[static_cast<long>(p) * lda + i] : a[static_cast<long>(i) * lda + p]) *
                 (trans_b ? b[static_cast<long>(j) * ldb + p] : b[static_cast<long>(p) * ldb + j]);
        T& out = c[static_cast<long>(i) * ldc + j];
        out = accumulate ? out + sum : sum;
      }
    return;
  }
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

template void gemm<float>(bool, bool, int, int, int, const float*, int, const float*, int, float*, int, bool);
template void gemm<double>(bool, bool, int, int, int, const double*, int, const double*, int, double*, int, bool);

}  // namespace raygate::train::nn
