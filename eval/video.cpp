// MP4 through OpenCV's VideoWriter (mp4v), or a PNG strip of tiles.
#include "eval/video.hpp"

#include <filesystem>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

namespace raygate::eval {
namespace {
bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
}  // namespace

struct FrameSink::Writer {
  cv::VideoWriter video;
};

std::string png_path_for(const std::string& path) {
  std::filesystem::path p(path);
  p.replace_extension(".png");
  return p.string();
}

FrameSink::FrameSink(const std::string& path, cv::Size frame_size, double fps, int columns)
    : path_(path), size_(frame_size), columns_(columns) {
  if (frame_size.width <= 0 || frame_size.height <= 0) throw std::invalid_argument("video frame size must be positive");
  if (columns < 1) throw std::invalid_argument("video strip columns must be at least 1");
  if (ends_with(path, ".mp4")) {
    writer_ = std::make_unique<Writer>();
    bool ok = false;
    try {
      ok = writer_->video.open(path, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, frame_size, true);
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok) {  // no encoder or no writable path: keep the frames as a strip instead
      writer_.reset();
      fell_back_ = true;
      path_ = png_path_for(path);
    }
  } else if (!ends_with(path, ".png")) {
    throw std::invalid_argument("video path must end in .mp4 or .png: " + path);
  }
}

FrameSink::~FrameSink() {
  if (writer_) writer_->video.release();
}

void FrameSink::add(const cv::Mat& frame) {
  if (closed_) throw std::logic_error("video " + path_ + " is already closed");
  if (frame.type() != CV_8UC3 || frame.size() != size_)
    throw std::invalid_argument("video frame must be " + std::to_string(size_.width) + "x" +
                                std::to_string(size_.height) + " BGR");
  if (writer_) writer_->video.write(frame);
  else strip_.push_back(frame.clone());
  ++frames_;
}

VideoResult FrameSink::close() {
  if (closed_) throw std::logic_error("video " + path_ + " is already closed");
  closed_ = true;
  VideoResult r{path_, writer_ ? "mp4" : "png", frames_, fell_back_};
  if (writer_) {
    writer_->video.release();
    writer_.reset();
    if (!std::filesystem::exists(path_)) throw std::runtime_error("cannot write video " + path_);
    return r;
  }
  if (strip_.empty()) throw std::runtime_error("video " + path_ + ": no frames to write");
  const int cols = std::min<int>(columns_, static_cast<int>(strip_.size()));
  const int rows = (static_cast<int>(strip_.size()) + cols - 1) / cols;
  cv::Mat canvas(rows * size_.height, cols * size_.width, CV_8UC3, cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < strip_.size(); ++i) {
    int c = static_cast<int>(i) % cols, row = static_cast<int>(i) / cols;
    strip_[i].copyTo(canvas(cv::Rect(c * size_.width, row * size_.height, size_.width, size_.height)));
  }
  bool ok = false;
  try {
    ok = cv::imwrite(path_, canvas);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) throw std::runtime_error("cannot write video strip " + path_);
  strip_.clear();
  return r;
}

}  // namespace raygate::eval
