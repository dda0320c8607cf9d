#pragma once
// Conv2d on channels-last (HWC) maps, no padding, as GEMMs over a space-to-depth view:
// the input is regrouped into s x s blocks of pixels (s the stride), a map `blocks`
// [Hb, Wb, s*s*C], and the kernel (zero-padded to q*s, q = ceil(k/s)) into q x q blocks.
// The conv is then a stride-1 conv with a q x q kernel over `blocks`, and for one kernel row a,
// the values every output position needs are q*s*s*C consecutive floats, one block row apart
// per position: a strided matrix view the GEMM reads in place, with no im2col copy.
//   out_padded [P' = (Ho-1)*Wb + Wo, Co] = sum over a of view_a [P', q*s*s*C] x Wp_a + bias
// Positions run over a row of Wb blocks (Wb = Wo + q - 1); the last q - 1 of each row are
// not outputs and are dropped. The weight is kept in PyTorch's layout [Co, C, k, k]
// (state_dict "convN.weight") and packed into Wp before each forward. Samples go to whichever
// thread is free; each thread's GEMMs run single-threaded. Each sample's weight gradient is
// kept apart and the samples are summed in order, so results depend on neither the schedule
// nor the thread count.
#include <string>
#include <vector>

#include "train/nn/parameter.hpp"

namespace raygate::train::nn {

struct Conv2dShape {
  int in_channels = 0, out_channels = 0, kernel = 0, stride = 1, in_height = 0, in_width = 0;

  int out_height() const { return (in_height - kernel) / stride + 1; }
  int out_width() const { return (in_width - kernel) / stride + 1; }
  int positions() const { return out_height() * out_width(); }
  int patch() const { return kernel * kernel * in_channels; }
  size_t in_size() const { return static_cast<size_t>(in_height) * in_width * in_channels; }
  size_t out_size() const { return static_cast<size_t>(positions()) * out_channels; }
  size_t weight_size() const { return static_cast<size_t>(patch()) * out_channels; }
  // Throws unless the image is at least one kernel large.
  void validate(const std::string& name) const;
};

template <class T>
class Conv2d {
 public:
  Conv2d(const std::string& name, const Conv2dShape& shape, bool relu);

  const Conv2dShape& shape() const { return shape_; }
  // Output positions (padded rows) per GEMM block; the default keeps a block's output in
  // cache. Tests force small tiles.
  void set_tile(int rows);
  int tile() const { return tile_; }
  bool relu() const { return relu_; }
  Parameter<T> weight;  // [Co, C, k, k]
  Parameter<T> bias;    // [Co]

  // in [B, H, W, C] -> out [B, Ho, Wo, Co] (overwritten).
  void forward(const T* in, T* out, int batch);
  // From the forward's in/out and dout [B, Ho, Wo, Co]: weight.grad and bias.grad +=, and
  // din [B, H, W, C] += dL/din unless din is null (conv1 needs no input gradient).
  // Must follow a forward with the same weights.
  void backward(const T* in, const T* out, const T* dout, T* din, int batch);

 private:
  struct Scratch {
    std::vector<T> blocks, dblocks;  // [Hb*Wb, s*s*C]: the input regrouped, its gradient
    std::vector<T> acc, grad;        // [P', Co]: output rows being summed, dL/d(pre-activation)
  };
  int padded_rows() const { return (shape_.out_height() - 1) * blocks_wide_ + shape_.out_width(); }
  int block_channels() const { return shape_.stride * shape_.stride * shape_.in_channels; }
  int padded_patch() const { return q_ * q_ * block_channels(); }  // K'
  void pack_weight();
  template <class Fn>
  void for_each_run(Fn fn) const;                         // the regrouping's contiguous runs
  void to_blocks(const T* in, T* blocks) const;           // in [H, W, C] -> blocks
  void add_from_blocks(const T* dblocks, T* din) const;   // din += the reverse regrouping
  void forward_rows(const T* blocks, T* out, Scratch& s, int r0, int r1) const;  // padded rows r0..r1
  // One sample's backward; its weight and bias gradients go to (overwrite) dweight, dbias.
  void backward_sample(const T* in, const T* out, const T* dout, T* din, Scratch& s, T* dweight, T* dbias) const;
  std::vector<Scratch>& scratch(int workers, bool backward);

  Conv2dShape shape_;
  bool relu_;
  int q_ = 1;             // kernel in blocks: ceil(k / s)
  int blocks_high_ = 1, blocks_wide_ = 1;  // Hb = Ho + q - 1, Wb = Wo + q - 1
  int tile_ = 1;          // padded output rows per GEMM block
  std::vector<T> packed_;  // Wp [K', Co], rows (a, b, py, px, c) for kh = a*s + py, kw = b*s + px
  std::vector<Scratch> scratch_;
  std::vector<T> sample_dweight_, sample_dbias_;  // per sample: dWp^T [B, Co, K'], [B, Co]
  std::vector<T> dweight_total_;                  // dWp^T summed over the samples
};

}  // namespace raygate::train::nn
