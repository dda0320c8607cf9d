#pragma once
// Episode recordings. A FrameSink writes equal-sized BGR frames either as an MP4 video
// (OpenCV VideoWriter, fourcc mp4v) or as a PNG strip: the frames tiled left to right, top
// to bottom, `columns` per row. An .mp4 path whose writer cannot open falls back to a PNG
// strip beside it (same name, .png).
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace raygate::eval {

struct VideoResult {
  std::string path;    // the file actually written
  std::string format;  // "mp4" | "png"
  int frames = 0;
  bool fell_back = false;  // an .mp4 was asked for but the writer could not open
};

class FrameSink {
 public:
  // path ends in .mp4 or .png (else std::invalid_argument). frame_size: every frame's size.
  FrameSink(const std::string& path, cv::Size frame_size, double fps = 4, int columns = 8);
  ~FrameSink();
  FrameSink(const FrameSink&) = delete;
  FrameSink& operator=(const FrameSink&) = delete;

  // One BGR frame (CV_8UC3) of frame_size; throws std::invalid_argument otherwise.
  void add(const cv::Mat& frame);
  // Finishes the file (for a strip: tiles and writes it). Throws std::runtime_error naming
  // the path if it cannot be written. Called once.
  VideoResult close();

  int frames() const { return frames_; }

 private:
  std::string path_;
  cv::Size size_;
  int columns_;
  int frames_ = 0;
  bool closed_ = false;
  bool fell_back_ = false;
  struct Writer;
  std::unique_ptr<Writer> writer_;  // mp4
  std::vector<cv::Mat> strip_;  // png
};

// "out.mp4" -> "out.png".
std::string png_path_for(const std::string& path);

}  // namespace raygate::eval
