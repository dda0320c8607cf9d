#include "eval/mp4_plugin.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <filesystem>
#include <stdexcept>
#include <system_error>
#include <vector>

#include "mp4/mp4_api.h"

namespace raygate::eval {
namespace {
namespace fs = std::filesystem;

constexpr const char* kPluginName = "libraygate_mp4.so";

struct Plugin {
  decltype(&raygate_mp4_open) open = nullptr;
  decltype(&raygate_mp4_write) write = nullptr;
  decltype(&raygate_mp4_close) close = nullptr;
  std::string error;  // why it did not load
};

// The folders to look in: that of the file holding this code (the binary, or the Python
// extension), that of the running program, then the build tree's.
std::vector<fs::path> plugin_places() {
  std::vector<fs::path> places;
  std::error_code ec;
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&plugin_places), &info) && info.dli_fname && *info.dli_fname)
    places.push_back(fs::absolute(info.dli_fname, ec).lexically_normal().parent_path() / kPluginName);
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) places.push_back(exe.parent_path() / kPluginName);
  places.emplace_back(RAYGATE_MP4_PLUGIN);
  // The binary is also the running program: look in (and name) its folder once.
  std::vector<fs::path> distinct;
  for (const fs::path& place : places)
    if (std::find(distinct.begin(), distinct.end(), place) == distinct.end()) distinct.push_back(place);
  return distinct;
}

Plugin load_plugin() {
  Plugin p;
  std::string tried;
  for (const fs::path& place : plugin_places()) {
    std::error_code ec;
    if (!fs::exists(place, ec)) {
      tried += (tried.empty() ? "" : ", ") + place.string();
      continue;
    }
    void* handle = dlopen(place.c_str(), RTLD_NOW | RTLD_LOCAL);  // kept open for the process
    if (!handle) {
      p.error = std::string("cannot load ") + place.string() + ": " + dlerror();
      return p;
    }
    p.open = reinterpret_cast<decltype(p.open)>(dlsym(handle, "raygate_mp4_open"));
    p.write = reinterpret_cast<decltype(p.write)>(dlsym(handle, "raygate_mp4_write"));
    p.close = reinterpret_cast<decltype(p.close)>(dlsym(handle, "raygate_mp4_close"));
    if (!p.open || !p.write || !p.close) p = Plugin{nullptr, nullptr, nullptr, place.string() + " is not raygate's MP4 plugin"};
    return p;
  }
  p.error = std::string("no MP4 plugin (") + kPluginName + ") in " + tried;
  return p;
}

const Plugin& plugin() {
  static const Plugin p = load_plugin();
  return p;
}

}  // namespace

std::unique_ptr<Mp4Video> Mp4Video::open(const std::string& path, double fps, cv::Size size, std::string* why_not) {
  const Plugin& p = plugin();
  if (!p.open) {
    if (why_not) *why_not = p.error;
    return nullptr;
  }
  raygate_mp4* video = p.open(path.c_str(), fps, size.width, size.height);
  if (!video) {
    if (why_not) *why_not = "no MP4 encoder opens " + path;
    return nullptr;
  }
  return std::unique_ptr<Mp4Video>(new Mp4Video(video));
}

Mp4Video::~Mp4Video() { plugin().close(video_); }

void Mp4Video::write(const cv::Mat& frame) {
  if (plugin().write(video_, frame.data, frame.step) != 0) throw std::runtime_error("cannot write an MP4 frame");
}

}  // namespace raygate::eval
