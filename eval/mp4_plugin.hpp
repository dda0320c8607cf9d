#pragma once
// MP4 videos through the plugin libraygate_mp4.so (mp4/), opened with dlopen at the first
// video, so that raygate's other work never loads FFmpeg. Looked for beside the binary or
// the Python extension that runs this code, then in the build tree.
#include <memory>
#include <string>

#include <opencv2/core.hpp>

struct raygate_mp4;

namespace raygate::eval {

class Mp4Video {
 public:
  // Null when the plugin is not found or no encoder opens `path` (why: in `*why_not`).
  static std::unique_ptr<Mp4Video> open(const std::string& path, double fps, cv::Size size, std::string* why_not);
  ~Mp4Video();  // finishes the file
  Mp4Video(const Mp4Video&) = delete;
  Mp4Video& operator=(const Mp4Video&) = delete;

  // One BGR frame of the size given to open; throws std::runtime_error if it fails.
  void write(const cv::Mat& frame);

 private:
  explicit Mp4Video(raygate_mp4* video) : video_(video) {}
  raygate_mp4* video_;
};

}  // namespace raygate::eval
