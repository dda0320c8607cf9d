#pragma once
// Images raygate writes (plots, heatmaps, renders, video strips): encoded in memory by the
// name's ending (.png, .jpg, ...), then written as one atomic replace, like every file.
#include <string>

#include <opencv2/core.hpp>

namespace raygate::eval {

// Throws std::runtime_error "cannot write image <path>: <why>"; `path` is then as it was.
void write_image(const std::string& path, const cv::Mat& image);

}  // namespace raygate::eval
