#pragma once
// Conv2d on channels-last (HWC) maps, no padding, as im2col + GEMM:
//   in [B, H, W, C] -> col [P = Ho*Wo, K = k*k*C] (K in kh, kw, c order)
//   out [B, Ho, Wo, Co] = col x Wp [K, Co] + bias, ReLU fused when asked.
// col is never built whole: it is gathered in cache-sized blocks (a tile of positions, and for
// wide kernel rows one kernel row at a time) and each block's GEMM accumulates into out.
// The weight is kept in PyTorch's layout [Co, C, k, k] (state_dict "convN.weight") and packed
// into Wp before each forward. Samples go to whichever thread is free; each thread's GEMMs run
// single-threaded on its own (cache-resident) im2col buffer. Each sample's weight gradient is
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
  // How col is gathered: by kernel row or whole patches, `tile` output positions per block
  // (the default is chosen from the shape; tests force the other paths).
  void set_blocking(bool by_kernel_row, int tile);
  int tile() const { return tile_; }
  bool by_kernel_row() const { return by_kernel_row_; }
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
    std::vector<T> col, dcol, grad, dweight_row;  // dweight_row: one channel's summed [K]
  };
  void pack_weight();
  // A block of the im2col matrix: positions p0..p1, kernel rows kh0..kh1 (all kw, c).
  struct Block {
    int p0, p1, kh0, kh1;
  };
  std::vector<Block> blocks(int p0, int p1) const;
  void gather(const T* in, T* col, const Block& b) const;        // in -> col [p1-p0, (kh1-kh0)*k*C]
  void scatter_add(const T* col, T* in, const Block& b) const;   // in += col, the reverse
  void forward_rows(const T* in, T* out, Scratch& s, int p0, int p1) const;  // positions p0..p1
  // One sample's backward; its weight and bias gradients go to (overwrite) dweight, dbias.
  void backward_sample(const T* in, const T* out, const T* dout, T* din, Scratch& s, T* dweight, T* dbias) const;
  std::vector<Scratch>& scratch(int workers, bool backward);

  Conv2dShape shape_;
  bool relu_;
  int tile_ = 1;               // output positions per im2col block
  bool by_kernel_row_ = false;  // blocks of one kernel row (wide rows) or of whole patches
  std::vector<T> packed_;  // Wp [K, Co]
  std::vector<Scratch> scratch_;
  std::vector<T> sample_dweight_, sample_dbias_;  // per sample: [B, Co, K], [B, Co]
};

}  // namespace raygate::train::nn
