#include "train/nn/conv2d.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include <omp.h>

#include "train/nn/gemm.hpp"
#include "train/nn/relu.hpp"
#include "train/nn/threads.hpp"

namespace raygate::train::nn {

void Conv2dShape::validate(const std::string& name) const {
  if (in_channels < 1 || out_channels < 1 || kernel < 1 || stride < 1)
    throw std::runtime_error(name + ": channels, kernel and stride must be positive");
  if (in_height < kernel || in_width < kernel)
    throw std::runtime_error(name + ": input " + std::to_string(in_height) + "x" + std::to_string(in_width) +
                             " is smaller than its " + std::to_string(kernel) + "x" + std::to_string(kernel) + " kernel");
}

template <class T>
Conv2d<T>::Conv2d(const std::string& name, const Conv2dShape& shape, bool relu)
    : weight(name + ".weight", {shape.out_channels, shape.in_channels, shape.kernel, shape.kernel}),
      bias(name + ".bias", {shape.out_channels}),
      shape_(shape),
      relu_(relu),
      packed_(static_cast<size_t>(shape.patch()) * shape.out_channels) {
  shape.validate(name);
  // Wide kernel rows (k*C >= 256, conv2 and conv3) are gathered one kernel row at a time: the
  // GEMMs keep a deep inner dimension and each packs only that row's slice of the weight.
  // Narrow ones (conv1: 8*3) gather whole patches. Either way a tile of positions whose
  // patches take about 1 MB, in whole GEMM row blocks, so the buffers stay in cache.
  const bool by_row = shape.kernel * shape.in_channels >= 256;
  const int width = by_row ? shape.kernel * shape.in_channels : shape.patch();
  constexpr size_t kTileBytes = 1 << 20;
  const int rows = static_cast<int>(kTileBytes / (sizeof(T) * width));
  set_blocking(by_row, std::max(48, rows / 48 * 48));
}

template <class T>
void Conv2d<T>::pack_weight() {
  const int C = shape_.in_channels, Co = shape_.out_channels, k = shape_.kernel;
  for (int co = 0; co < Co; ++co)
    for (int c = 0; c < C; ++c)
      for (int kh = 0; kh < k; ++kh)
        for (int kw = 0; kw < k; ++kw)
          packed_[(static_cast<size_t>((kh * k + kw) * C + c)) * Co + co] = weight.value[((static_cast<size_t>(co) * C + c) * k + kh) * k + kw];
}

namespace {
// One kernel row of a patch: conv1's 8 pixels x 3 channels get a fixed-size copy (two vector
// moves); wide rows go to memmove.
template <class T>
inline void copy_run(const T* src, T* dst, int run) {
  if (run == 24) {
    T tmp[24];
    std::memcpy(tmp, src, sizeof tmp);
    std::memcpy(dst, tmp, sizeof tmp);
  } else {
    std::memcpy(dst, src, sizeof(T) * run);
  }
}
}  // namespace

template <class T>
void Conv2d<T>::gather(const T* in, T* col, const Block& b) const {
  const int Wo = shape_.out_width(), W = shape_.in_width, C = shape_.in_channels;
  const int s = shape_.stride, run = shape_.kernel * C, width = (b.kh1 - b.kh0) * run;
  for (int p = b.p0; p < b.p1; ++p) {
    const int oh = p / Wo, ow = p % Wo;
    T* dst = col + static_cast<size_t>(p - b.p0) * width;
    for (int kh = b.kh0; kh < b.kh1; ++kh) {
      const T* src = in + (static_cast<size_t>(oh * s + kh) * W + ow * s) * C;
      copy_run(src, dst + (kh - b.kh0) * run, run);
    }
  }
}

template <class T>
void Conv2d<T>::scatter_add(const T* col, T* in, const Block& b) const {
  const int Wo = shape_.out_width(), W = shape_.in_width, C = shape_.in_channels;
  const int s = shape_.stride, run = shape_.kernel * C, width = (b.kh1 - b.kh0) * run;
  for (int p = b.p0; p < b.p1; ++p) {
    const int oh = p / Wo, ow = p % Wo;
    const T* src = col + static_cast<size_t>(p - b.p0) * width;
    for (int kh = b.kh0; kh < b.kh1; ++kh) {
      T* dst = in + (static_cast<size_t>(oh * s + kh) * W + ow * s) * C;
      const T* row = src + (kh - b.kh0) * run;
      for (int i = 0; i < run; ++i) dst[i] += row[i];
    }
  }
}

template <class T>
void Conv2d<T>::set_blocking(bool by_kernel_row, int tile) {
  if (tile < 1) throw std::runtime_error("conv tile must be at least one position");
  by_kernel_row_ = by_kernel_row;
  tile_ = std::min(tile, shape_.positions());
}

template <class T>
std::vector<typename Conv2d<T>::Block> Conv2d<T>::blocks(int p0, int p1) const {
  std::vector<Block> out;
  const int k = shape_.kernel, step = by_kernel_row_ ? 1 : k;
  for (int q0 = p0; q0 < p1; q0 += tile_)
    for (int kh = 0; kh < k; kh += step) out.push_back({q0, std::min(p1, q0 + tile_), kh, kh + step});
  return out;
}

template <class T>
std::vector<typename Conv2d<T>::Scratch>& Conv2d<T>::scratch(int workers, bool backward) {
  if (static_cast<int>(scratch_.size()) < workers) scratch_.resize(workers);
  const int width = by_kernel_row_ ? shape_.kernel * shape_.in_channels : shape_.patch();
  const size_t col = static_cast<size_t>(tile_) * width;
  for (int t = 0; t < workers; ++t) {
    Scratch& s = scratch_[t];
    s.col.resize(col);
    if (backward) {
      s.dcol.resize(col);
      s.grad.resize(shape_.out_size());
      s.dweight_row.resize(shape_.patch());
    }
  }
  return scratch_;
}

// Positions p0..p1 of one sample: out = bias, then out += gathered patches x Wp, block by block.
template <class T>
void Conv2d<T>::forward_rows(const T* in, T* out, Scratch& s, int p0, int p1) const {
  const int Co = shape_.out_channels, run = shape_.kernel * shape_.in_channels;
  const T* b = bias.value.data();
  for (int p = p0; p < p1; ++p) std::copy(b, b + Co, out + static_cast<size_t>(p) * Co);
  for (const Block& blk : blocks(p0, p1)) {
    const int width = (blk.kh1 - blk.kh0) * run;
    gather(in, s.col.data(), blk);
    gemm(false, false, blk.p1 - blk.p0, Co, width, s.col.data(), width, packed_.data() + static_cast<size_t>(blk.kh0) * run * Co, Co,
         out + static_cast<size_t>(blk.p0) * Co, Co, true);
  }
  if (relu_) ReLU::forward(out + static_cast<size_t>(p0) * Co, out + static_cast<size_t>(p0) * Co, static_cast<size_t>(p1 - p0) * Co);
}

template <class T>
void Conv2d<T>::forward(const T* in, T* out, int batch) {
  pack_weight();
  const int workers = threads();
  auto& sc = scratch(workers, false);
  const size_t is = shape_.in_size(), os = shape_.out_size();
  const int P = shape_.positions();
  if (batch >= workers) {  // whole samples per thread
#pragma omp parallel num_threads(workers) if (workers > 1)
    {
      const int t = omp_get_thread_num();
      // Samples are independent: hand them out as threads come free (a thread the OS
      // descheduled does not hold the others up).
#pragma omp for schedule(dynamic, 1)
      for (int b = 0; b < batch; ++b) forward_rows(in + b * is, out + b * os, sc[t], 0, P);
    }
  } else {  // fewer samples than threads (small inference batches): split the positions
    for (int b = 0; b < batch; ++b) {
#pragma omp parallel num_threads(workers)
      {
        const int t = omp_get_thread_num();
        const auto [p0, p1] = partition(P, omp_get_num_threads(), t);
        forward_rows(in + b * is, out + b * os, sc[t], p0, p1);
      }
    }
  }
}

template <class T>
void Conv2d<T>::backward_sample(const T* in, const T* out, const T* dout, T* din, Scratch& s, T* dweight,
                                T* dbias) const {
  const int P = shape_.positions(), Co = shape_.out_channels, run = shape_.kernel * shape_.in_channels;
  const size_t n = shape_.out_size();
  T* g = s.grad.data();  // dL/d(pre-activation) [P, Co]
  if (relu_) ReLU::mask(out, dout, g, n);
  else std::copy(dout, dout + n, g);
  std::fill(dbias, dbias + Co, T(0));
  for (int p = 0; p < P; ++p)
    for (int co = 0; co < Co; ++co) dbias[co] += g[static_cast<size_t>(p) * Co + co];
  for (const Block& blk : blocks(0, P)) {
    const int rows = blk.p1 - blk.p0, width = (blk.kh1 - blk.kh0) * run;
    const T* gq = g + static_cast<size_t>(blk.p0) * Co;
    const size_t k0 = static_cast<size_t>(blk.kh0) * run;  // first patch column of this block
    gather(in, s.col.data(), blk);
    // dWp^T [Co, K] += g^T col (this orientation runs faster than col^T g for these shapes);
    // the first tile of positions writes its columns, so dweight needs no clearing first.
    gemm(true, false, Co, width, rows, gq, Co, s.col.data(), width, dweight + k0, shape_.patch(), blk.p0 > 0);
    if (din) {
      gemm(false, true, rows, width, Co, gq, Co, packed_.data() + k0 * Co, Co, s.dcol.data(), width, false);  // dcol = g Wp^T
      scatter_add(s.dcol.data(), din, blk);
    }
  }
}

template <class T>
void Conv2d<T>::backward(const T* in, const T* out, const T* dout, T* din, int batch) {
  const int workers = std::max(1, std::min(threads(), batch));
  auto& sc = scratch(workers, true);
  const size_t is = shape_.in_size(), os = shape_.out_size(), nw = packed_.size();
  const int Co = shape_.out_channels;
  // Each sample's weight gradient has its own buffer and they are summed in sample order,
  // so samples can go to whichever thread is free and the result still does not depend on
  // the schedule (nor on the thread count).
  sample_dweight_.resize(static_cast<size_t>(batch) * nw);
  sample_dbias_.resize(static_cast<size_t>(batch) * Co);
  auto one = [&](int b, Scratch& s) {
    backward_sample(in + b * is, out + b * os, dout + b * os, din ? din + b * is : nullptr, s,
                    sample_dweight_.data() + b * nw, sample_dbias_.data() + b * Co);
  };
  if (workers == 1) {
    for (int b = 0; b < batch; ++b) one(b, sc[0]);
  } else {
#pragma omp parallel num_threads(workers)
    {
      const int t = omp_get_thread_num();
#pragma omp for schedule(dynamic, 1)
      for (int b = 0; b < batch; ++b) one(b, sc[t]);
    }
  }
  // Per output channel (in parallel): sum the samples' rows in sample order and unpack
  // dWp^T [Co, (kh, kw, c)] into PyTorch's [Co, C, k, k].
  const int C = shape_.in_channels, k = shape_.kernel, K = shape_.patch();
#pragma omp parallel for schedule(static) num_threads(workers) if (workers > 1 && nw * batch > (1u << 16))
  for (int co = 0; co < Co; ++co) {
    T* sum = sc[omp_get_thread_num()].dweight_row.data();
    const T* first = sample_dweight_.data() + static_cast<size_t>(co) * K;
    std::copy(first, first + K, sum);
    for (int b = 1; b < batch; ++b) {
      const T* row = first + b * nw;
      for (int i = 0; i < K; ++i) sum[i] += row[i];
    }
    T* out = weight.grad.data() + static_cast<size_t>(co) * K;
    for (int c = 0; c < C; ++c)
      for (int kh = 0; kh < k; ++kh)
        for (int kw = 0; kw < k; ++kw) out[(c * k + kh) * k + kw] += sum[(kh * k + kw) * C + c];
    for (int b = 0; b < batch; ++b) bias.grad[co] += sample_dbias_[static_cast<size_t>(b) * Co + co];
  }
}

template class Conv2d<float>;
template class Conv2d<double>;

}  // namespace raygate::train::nn
