#include "eval/image_file.hpp"

#include <filesystem>
#include <stdexcept>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "base/atomic_file.hpp"

namespace raygate::eval {

void write_image(const std::string& path, const cv::Mat& image) {
  const std::string ending = std::filesystem::path(path).extension().string();
  std::vector<uchar> bytes;
  bool ok = false;
  try {
    ok = !ending.empty() && cv::imencode(ending, image, bytes);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok)
    throw std::runtime_error("cannot write image " + path + ": cannot encode it as " +
                             (ending.empty() ? "(no ending)" : ending));
  write_file_atomically(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace raygate::eval
