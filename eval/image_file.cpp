#include "eval/image_file.hpp"

#include <filesystem>
#include <stdexcept>

#include "base/atomic_file.hpp"
#include "eval/png.hpp"

namespace raygate::eval {

void write_image(const std::string& path, const cv::Mat& image) {
  if (std::filesystem::path(path).extension() != ".png")
    throw std::runtime_error("cannot write image " + path + ": raygate writes PNG images, name it *.png");
  std::string bytes;
  try {
    bytes = encode_png(image);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error("cannot write image " + path + ": " + e.what());
  }
  write_file_atomically(path, bytes);
}

}  // namespace raygate::eval
