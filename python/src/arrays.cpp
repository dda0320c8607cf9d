#include "python/src/arrays.hpp"

#include <opencv2/imgproc.hpp>

namespace raygate::python {

py::array_t<int64_t> token_array(const std::vector<int>& tokens) {
  py::array_t<int64_t> out(static_cast<py::ssize_t>(tokens.size()));
  int64_t* dst = out.mutable_data();
  for (size_t i = 0; i < tokens.size(); ++i) dst[i] = tokens[i];
  return out;
}

py::array_t<uint8_t> rgb_array_of(const cv::Mat& bgr) {
  auto out = pixel_array({bgr.rows, bgr.cols, 3});
  cv::Mat view(bgr.rows, bgr.cols, CV_8UC3, out.mutable_data());
  cv::cvtColor(bgr, view, cv::COLOR_BGR2RGB);
  return out;
}

}  // namespace raygate::python
