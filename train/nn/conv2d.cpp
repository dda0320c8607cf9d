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
      relu_(relu) {
  shape.validate(name);
  q_ = (shape.kernel + shape.stride - 1) / shape.stride;
  blocks_high_ = shape.out_height() + q_ - 1;
  blocks_wide_ = shape.out_width() + q_ - 1;
  packed_.assign(static_cast<size_t>(padded_patch()) * shape.out_channels, T(0));
  // A block's output rows take about 512 KB, so they stay in cache across the q GEMMs.
  constexpr size_t kTileBytes = 512 << 10;
  set_tile(std::max(48, static_cast<int>(kTileBytes / (sizeof(T) * shape.out_channels)) / 48 * 48));
}

template <class T>
void Conv2d<T>::set_tile(int rows) {
  if (rows < 1) throw std::runtime_error("conv tile must be at least one position");
  tile_ = std::min(rows, padded_rows());
}

// Wp row (a, b, py, px, c) holds weight [co, c, a*s + py, b*s + px]; taps past the kernel
// (when s does not divide k) stay zero.
template <class T>
void Conv2d<T>::pack_weight() {
  const int C = shape_.in_channels, Co = shape_.out_channels, k = shape_.kernel, s = shape_.stride;
  size_t row = 0;
  for (int a = 0; a < q_; ++a)
    for (int b = 0; b < q_; ++b)
      for (int py = 0; py < s; ++py)
        for (int px = 0; px < s; ++px) {
          const int kh = a * s + py, kw = b * s + px;
          for (int c = 0; c < C; ++c, ++row) {
            if (kh >= k || kw >= k) continue;
            T* dst = packed_.data() + row * Co;
            for (int co = 0; co < Co; ++co) dst[co] = weight.value[((static_cast<size_t>(co) * C + c) * k + kh) * k + kw];
          }
        }
}

// The regrouping, run by run: block (i, j) holds, for each py, the s*C floats of image row
// i*s + py from column j*s on. fn(block offset, image offset, floats inside the image: s*C,
// fewer at the right edge, 0 past the bottom or right).
template <class T>
template <class Fn>
void Conv2d<T>::for_each_run(Fn fn) const {
  const int H = shape_.in_height, W = shape_.in_width, C = shape_.in_channels, s = shape_.stride;
  const int Cb = block_channels();
  for (int i = 0; i < blocks_high_; ++i)
    for (int py = 0; py < s; ++py) {
      const int y = i * s + py;
      for (int j = 0; j < blocks_wide_; ++j) {
        const int x = j * s, inside = y < H ? std::clamp(W - x, 0, s) * C : 0;
        fn((static_cast<size_t>(i) * blocks_wide_ + j) * Cb + static_cast<size_t>(py) * s * C,
           (static_cast<size_t>(y) * W + x) * C, inside);
      }
    }
}

// blocks [(i*Wb + j), (py*s + px)*C + c] = in [i*s + py, j*s + px, c], zero past the image.
template <class T>
void Conv2d<T>::to_blocks(const T* in, T* blocks) const {
  const int run = shape_.stride * shape_.in_channels;
  for_each_run([&](size_t block, size_t image, int inside) {
    if (inside > 0) std::memcpy(blocks + block, in + image, sizeof(T) * inside);
    std::fill(blocks + block + inside, blocks + block + run, T(0));
  });
}

template <class T>
void Conv2d<T>::add_from_blocks(const T* dblocks, T* din) const {
  for_each_run([&](size_t block, size_t image, int inside) {
    for (int e = 0; e < inside; ++e) din[image + e] += dblocks[block + e];
  });
}

template <class T>
std::vector<typename Conv2d<T>::Scratch>& Conv2d<T>::scratch(int workers, bool backward) {
  if (static_cast<int>(scratch_.size()) < workers) scratch_.resize(workers);
  const size_t nb = static_cast<size_t>(blocks_high_) * blocks_wide_ * block_channels();
  for (int t = 0; t < workers; ++t) {
    Scratch& s = scratch_[t];
    s.blocks.resize(nb);
    s.acc.resize(static_cast<size_t>(tile_) * shape_.out_channels);
    if (backward) {
      s.dblocks.resize(nb);
      s.grad.resize(static_cast<size_t>(padded_rows()) * shape_.out_channels);
    }
  }
  return scratch_;
}

// Padded output rows r0..r1 of one sample: acc = bias + sum over kernel rows a of the strided
// view of `blocks` x Wp_a, then the real positions (ReLU'd) to out.
template <class T>
void Conv2d<T>::forward_rows(const T* blocks, T* out, Scratch& s, int r0, int r1) const {
  const int Co = shape_.out_channels, Wo = shape_.out_width(), Cb = block_channels(), width = q_ * Cb;
  for (int t0 = r0; t0 < r1; t0 += tile_) {
    const int rows = std::min(tile_, r1 - t0);
    T* acc = s.acc.data();
    for (int r = 0; r < rows; ++r) std::copy(bias.value.begin(), bias.value.end(), acc + static_cast<size_t>(r) * Co);
    for (int a = 0; a < q_; ++a)
      gemm(false, false, rows, Co, width, blocks + (static_cast<size_t>(t0) + a * blocks_wide_) * Cb, Cb,
           packed_.data() + static_cast<size_t>(a) * width * Co, Co, acc, Co, true);
    for (int r = 0; r < rows; ++r) {
      const int p = t0 + r, oh = p / blocks_wide_, ow = p % blocks_wide_;
      if (ow >= Wo) continue;  // a block column past the last output
      T* dst = out + (static_cast<size_t>(oh) * Wo + ow) * Co;
      const T* src = acc + static_cast<size_t>(r) * Co;
      if (relu_) ReLU::forward(src, dst, Co);
      else std::copy(src, src + Co, dst);
    }
  }
}

template <class T>
void Conv2d<T>::forward(const T* in, T* out, int batch) {
  pack_weight();
  const int workers = threads();
  auto& sc = scratch(workers, false);
  const size_t is = shape_.in_size(), os = shape_.out_size();
  const int rows = padded_rows();
  if (batch >= workers) {  // whole samples per thread
#pragma omp parallel num_threads(workers) if (workers > 1)
    {
      Scratch& s = sc[omp_get_thread_num()];
      // Samples are independent: hand them out as threads come free (a thread the OS
      // descheduled does not hold the others up).
#pragma omp for schedule(dynamic, 1)
      for (int b = 0; b < batch; ++b) {
        to_blocks(in + b * is, s.blocks.data());
        forward_rows(s.blocks.data(), out + b * os, s, 0, rows);
      }
    }
  } else {  // fewer samples than threads (small inference batches): split the rows
    for (int b = 0; b < batch; ++b) {
      to_blocks(in + b * is, sc[0].blocks.data());
#pragma omp parallel num_threads(workers)
      {
        const int t = omp_get_thread_num();
        const auto [r0, r1] = partition(rows, omp_get_num_threads(), t);
        forward_rows(sc[0].blocks.data(), out + b * os, sc[t], r0, r1);
      }
    }
  }
}

template <class T>
void Conv2d<T>::backward_sample(const T* in, const T* out, const T* dout, T* din, Scratch& s, T* dweight,
                                T* dbias) const {
  const int Co = shape_.out_channels, Wo = shape_.out_width(), Cb = block_channels(), width = q_ * Cb;
  const int rows = padded_rows(), K = padded_patch();
  T* g = s.grad.data();  // dL/d(pre-activation) on the padded rows, zero on the dropped ones
  std::fill(dbias, dbias + Co, T(0));
  for (int p = 0; p < rows; ++p) {
    T* gp = g + static_cast<size_t>(p) * Co;
    const int oh = p / blocks_wide_, ow = p % blocks_wide_;
    if (ow >= Wo) {
      std::fill(gp, gp + Co, T(0));
      continue;
    }
    const size_t o = (static_cast<size_t>(oh) * Wo + ow) * Co;
    if (relu_) ReLU::mask(out + o, dout + o, gp, Co);
    else std::copy(dout + o, dout + o + Co, gp);
    for (int co = 0; co < Co; ++co) dbias[co] += gp[co];
  }
  to_blocks(in, s.blocks.data());
  if (din) std::fill(s.dblocks.begin(), s.dblocks.end(), T(0));
  for (int t0 = 0; t0 < rows; t0 += tile_) {
    const int n = std::min(tile_, rows - t0);
    const T* gt = g + static_cast<size_t>(t0) * Co;
    for (int a = 0; a < q_; ++a) {
      // Kernel row a's weight gradient, dWp_a^T [Co, q*Cb] += g^T view_a; the first tile
      // writes, so dweight needs no clearing.
      gemm(true, false, Co, width, n, gt, Co, s.blocks.data() + (static_cast<size_t>(t0) + a * blocks_wide_) * Cb, Cb,
           dweight + static_cast<size_t>(a) * width, K, t0 > 0);
      if (!din) continue;
      // Kernel tap (a, b) sends g Wp_ab^T to the blocks a rows down and b columns across: one
      // block per row, so the GEMM adds into dblocks in place.
      for (int b = 0; b < q_; ++b)
        gemm(false, true, n, Cb, Co, gt, Co, packed_.data() + static_cast<size_t>(a * q_ + b) * Cb * Co, Co,
             s.dblocks.data() + (static_cast<size_t>(t0) + a * blocks_wide_ + b) * Cb, Cb, true);
    }
  }
  if (din) add_from_blocks(s.dblocks.data(), din);
}

template <class T>
void Conv2d<T>::backward(const T* in, const T* out, const T* dout, T* din, int batch) {
  const int workers = std::max(1, std::min(threads(), batch));
  auto& sc = scratch(workers, true);
  const int Co = shape_.out_channels, K = padded_patch();
  const size_t is = shape_.in_size(), os = shape_.out_size(), nw = static_cast<size_t>(K) * Co;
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
  // Sum the samples in sample order, then unpack into PyTorch's [Co, C, k, k], dropping the
  // padded taps.
  const int C = shape_.in_channels, k = shape_.kernel, s = shape_.stride;
  dweight_total_.resize(nw);
#pragma omp parallel for schedule(static) num_threads(workers) if (workers > 1 && nw * batch > (1u << 16))
  for (long e = 0; e < static_cast<long>(nw); ++e) {
    T sum = sample_dweight_[e];
    for (int b = 1; b < batch; ++b) sum += sample_dweight_[b * nw + e];
    dweight_total_[e] = sum;
  }
  const T* total = dweight_total_.data();
#pragma omp parallel for schedule(static) num_threads(workers) if (workers > 1 && nw > (1u << 16))
  for (int co = 0; co < Co; ++co) {
    T* grad = weight.grad.data() + static_cast<size_t>(co) * C * k * k;
    int i = 0;  // column of dWp^T: (a, b, py, px, c)
    for (int a = 0; a < q_; ++a)
      for (int b = 0; b < q_; ++b)
        for (int py = 0; py < s; ++py)
          for (int px = 0; px < s; ++px) {
            const int kh = a * s + py, kw = b * s + px;
            for (int c = 0; c < C; ++c, ++i)
              if (kh < k && kw < k)
                grad[(c * k + kh) * k + kw] += total[static_cast<size_t>(co) * K + i];
          }
    for (int b = 0; b < batch; ++b) bias.grad[co] += sample_dbias_[static_cast<size_t>(b) * Co + co];
  }
}

template class Conv2d<float>;
template class Conv2d<double>;

}  // namespace raygate::train::nn
