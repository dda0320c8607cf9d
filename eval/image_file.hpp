#pragma once
// Images raygate writes (plots, heatmaps, renders, video strips): PNG (eval/png.hpp),
// encoded in memory, then written as one atomic replace, like every file.
#include <string>

#include <opencv2/core.hpp>

namespace raygate::eval {

// Throws std::runtime_error "cannot write image <path>: <why>" (also for a name not ending
// in .png); `path` is then as it was.
void write_image(const std::string& path, const cv::Mat& image);

}  // namespace raygate::eval
