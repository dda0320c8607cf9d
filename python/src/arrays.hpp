#pragma once
// numpy arrays that C++ writes into directly: the array owns its buffer, the renderer or
// OpenCV fills it, and Python receives it without a per-pixel copy.
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>
#include <pybind11/numpy.h>

namespace raygate::python {

namespace py = pybind11;

// An uninitialised uint8 array of this shape (e.g. {n, height, width, 3}).
inline py::array_t<uint8_t> pixel_array(std::vector<py::ssize_t> shape) { return py::array_t<uint8_t>(shape); }

// The token ids as an int64 array, filled in place (numpy's own copy would release the GIL
// mid-call, which the VecEnv test of the GIL release relies on not happening).
py::array_t<int64_t> token_array(const std::vector<int>& tokens);

// An RGB numpy array holding the BGR image (OpenCV converts straight into the array's buffer).
py::array_t<uint8_t> rgb_array_of(const cv::Mat& bgr);

}  // namespace raygate::python
