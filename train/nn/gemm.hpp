#pragma once
// The one matrix product every layer uses, on row-major buffers (BLAS-like, single-threaded):
//   C [m x n] (row stride ldc)  =  (accumulate ? C : 0)  +  op(A) [m x k] * op(B) [k x n]
// op(A) = A [m x k] (row stride lda), or A^T for A stored [k x m]; likewise B.
// Results never depend on the buffers' alignment: Eigen's GEMM packs its operands, and the
// tiny products Eigen would evaluate coefficient-wise (whose vectorised dot products start at
// an aligned address, so their rounding depends on where the data sits) are done in plain
// loops here. That keeps training bitwise reproducible for a fixed thread count.
namespace raygate::train::nn {

template <class T>
void gemm(bool trans_a, bool trans_b, int m, int n, int k, const T* a, int lda, const T* b, int ldb, T* c, int ldc,
          bool accumulate);

}  // namespace raygate::train::nn
