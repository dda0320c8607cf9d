// raygate's PNG writer against libpng (through OpenCV's decoder): every pixel comes back,
// grey and colour, odd sizes; other image types and other file endings are refused with one
// line, and a refused write leaves the file that was there.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "eval/image_file.hpp"
#include "eval/png.hpp"
#include "tests/scratch_test.hpp"

namespace raygate::eval {
namespace {

cv::Mat random_image(int rows, int cols, int type, uint64_t seed) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

cv::Mat decode(const std::string& png) {
  const std::vector<uchar> bytes(png.begin(), png.end());
  return cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
}

TEST(Png, ColourImagesDecodeToTheSamePixels) {
  for (const cv::Size size : {cv::Size(1, 1), cv::Size(7, 3), cv::Size(300, 168)}) {
    const cv::Mat image = random_image(size.height, size.width, CV_8UC3, size.area());
    const cv::Mat back = decode(encode_png(image));
    ASSERT_EQ(back.type(), CV_8UC3) << size;
    ASSERT_EQ(back.size(), image.size());
    EXPECT_EQ(cv::norm(back, image, cv::NORM_INF), 0) << size;  // BGR in, BGR out: no channel swapped
  }
}

TEST(Png, GreyImagesAndViewsDecodeToTheSamePixels) {
  const cv::Mat grey = random_image(5, 11, CV_8UC1, 3);
  const cv::Mat back = decode(encode_png(grey));
  ASSERT_EQ(back.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(back, grey, cv::NORM_INF), 0);
  // A view into a larger image: rows are `step` apart, not `cols * channels`.
  const cv::Mat big = random_image(40, 50, CV_8UC3, 4), view = big(cv::Rect(3, 5, 17, 9));
  EXPECT_EQ(cv::norm(decode(encode_png(view)), view, cv::NORM_INF), 0);
}

TEST(Png, OtherImageTypesAreRefused) {
  EXPECT_THROW(encode_png(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(encode_png(cv::Mat(4, 4, CV_32FC3)), std::invalid_argument);
  EXPECT_THROW(encode_png(cv::Mat(4, 4, CV_8UC4)), std::invalid_argument);
}

TEST(Png, WriteImageRefusesOtherEndingsAndKeepsTheFileThatWasThere) {
  ScratchDir dir("png");
  const std::string path = dir / "figure.jpg";
  std::ofstream(path) << "earlier";
  try {
    write_image(path, random_image(4, 4, CV_8UC3, 1));
    FAIL() << "a .jpg was written";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "cannot write image " + path + ": raygate writes PNG images, name it *.png");
  }
  std::stringstream kept;
  kept << std::ifstream(path).rdbuf();
  EXPECT_EQ(kept.str(), "earlier");

  const cv::Mat image = random_image(6, 9, CV_8UC3, 2);
  write_image(dir / "figure.png", image);
  EXPECT_EQ(cv::norm(cv::imread(dir / "figure.png", cv::IMREAD_UNCHANGED), image, cv::NORM_INF), 0);
}

}  // namespace
}  // namespace raygate::eval
