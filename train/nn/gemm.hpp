#pragma once
// The one matrix product every layer uses, on row-major buffers (BLAS-like, single-threaded):
//   C [m x n] (row stride ldc)  =  (accumulate ? C : 0)  +  op(A) [m x k] * op(B) [k x n]
// op(A) = A [m x k] (row stride lda), or A^T for A stored [k x m]; likewise B. An operand's
// stride may be shorter than its rows (overlapping rows: the convolutions' strided views).
//
// Two kernels do the work, chosen once per process (gemm_backend): OpenBLAS, whose AVX2
// kernels are 1.3-1.6x Eigen's on the convolutions' shapes on an AVX2 machine, and Eigen,
// kept where the build targets AVX-512 (Eigen's AVX-512 kernel was measured at 68-76% of
// the roofline there, and Debian's OpenBLAS 0.3.21 does not pick AVX-512 kernels on AMD).
// RAYGATE_GEMM=eigen|openblas in the environment overrides the choice.
//
// Results never depend on the buffers' alignment: both kernels pack their operands, and the
// tiny products (which Eigen would evaluate coefficient-wise, with vectorised dot products
// whose rounding depends on where the data sits) are done in plain loops here. That keeps
// training bitwise reproducible for a fixed thread count and kernel.
namespace raygate::train::nn {

enum class GemmBackend { eigen, openblas };

// The kernel this process uses; throws std::invalid_argument on a bad RAYGATE_GEMM.
GemmBackend gemm_backend();
const char* gemm_backend_name(GemmBackend backend);

template <class T>
void gemm(bool trans_a, bool trans_b, int m, int n, int k, const T* a, int lda, const T* b, int ldb, T* c, int ldc,
          bool accumulate);

// The same product through one named kernel (for tests and benchmarks).
template <class T>
void gemm_with(GemmBackend backend, bool trans_a, bool trans_b, int m, int n, int k, const T* a, int lda, const T* b,
               int ldb, T* c, int ldc, bool accumulate);

}  // namespace raygate::train::nn
