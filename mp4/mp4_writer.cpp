// The MP4 plugin: OpenCV's VideoWriter (fourcc mp4v) behind the C interface of mp4_api.h.
#include "mp4/mp4_api.h"

#include <new>

#include <opencv2/videoio.hpp>

struct raygate_mp4 {
  cv::VideoWriter video;
  cv::Size size;
};

extern "C" raygate_mp4* raygate_mp4_open(const char* path, double fps, int width, int height) {
  raygate_mp4* v = new (std::nothrow) raygate_mp4;
  if (!v) return nullptr;
  v->size = cv::Size(width, height);
  try {
    if (v->video.open(path, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps, v->size, true)) return v;
  } catch (const cv::Exception&) {
  }
  delete v;
  return nullptr;
}

extern "C" int raygate_mp4_write(raygate_mp4* v, const unsigned char* bgr, size_t row_step) {
  try {
    v->video.write(cv::Mat(v->size, CV_8UC3, const_cast<unsigned char*>(bgr), row_step));
    return 0;
  } catch (const cv::Exception&) {
    return -1;
  }
}

extern "C" void raygate_mp4_close(raygate_mp4* v) {
  try {
    v->video.release();
  } catch (const cv::Exception&) {
  }
  delete v;
}
