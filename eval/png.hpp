#pragma once
// PNG encoding of 8-bit images (grey or BGR), with libdeflate: raygate's own writer, so that
// the binary and the Python module need not load OpenCV's image codecs (and through them
// GDAL and some 140 shared libraries) at every start.
#include <string>

#include <opencv2/core.hpp>

namespace raygate::eval {

// The PNG file of `image` (CV_8UC1 -> greyscale, CV_8UC3 BGR -> RGB), as bytes. Throws
// std::invalid_argument for any other type or an empty image.
std::string encode_png(const cv::Mat& image);

}  // namespace raygate::eval
