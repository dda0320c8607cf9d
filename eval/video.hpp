#pragma once
// Episode recordings. A FrameSink writes equal-sized BGR frames either as an MP4 video
// (mp4v, through the plugin of eval/mp4_plugin.hpp) or as a PNG strip: the frames tiled left to right, top
// to bottom, `columns` per row. An .mp4 path whose writer cannot open falls back to a PNG
// strip beside it (same name, .png).
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "generator/catalog.hpp"
#include "generator/config.hpp"
#include "generator/renderer.hpp"
#include "generator/rollout.hpp"

namespace raygate::eval {

struct VideoResult {
  std::string path;    // the file actually written
  std::string format;  // "mp4" | "png"
  int frames = 0;
  bool fell_back = false;  // an .mp4 was asked for but the writer could not open
  std::string why_fell_back;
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
  std::string why_fell_back_;
  struct Writer;
  std::unique_ptr<Writer> writer_;  // mp4
  std::vector<cv::Mat> strip_;  // png
};

// Records evaluation episodes like the paper's policy-execution figure: for every state,
// the first-person frame beside the bird's-eye map with the trajectory so far, captioned
// with the instruction, the step and the action taken; then one more frame of the final
// state captioned with the outcome. An episode of length L gives L + 1 frames. Use as the
// sink of evaluate_accuracy(..., record_frames = true); episodes past `max_episodes` are
// ignored.
class EpisodeRecorder final : public RolloutSink {
 public:
  EpisodeRecorder(const std::string& path, const EnvConfig& config, int max_episodes = 4,
                  const Catalog& catalog = Catalog::standard());
  ~EpisodeRecorder() override;
  void consume(EpisodeTrace&& trace) override;
  // Writes the file; throws std::runtime_error when no episode was recorded.
  VideoResult close();
  int episodes() const { return episodes_; }

 private:
  void add(const cv::Mat& composed);

  std::string path_;
  EnvConfig config_;
  int max_episodes_;
  const Catalog* catalog_;
  Renderer renderer_;  // draws the final state, which the rollout does not record
  int episodes_ = 0;
  std::unique_ptr<FrameSink> sink_;  // opened at the first frame, when its size is known
};

// The map's side in the videos; the frame is enlarged to its height.
inline constexpr int kVideoMapPixels = 336;

// The composed picture of one state (BGR): frame (RGB HWC, config's size) beside the map of
// `trajectory` (poses so far, the last one current), with `caption` beneath.
cv::Mat compose_state(const EnvConfig& config, const Episode& episode, const uint8_t* rgb,
                      const std::vector<Pose>& trajectory, const std::string& caption,
                      const Catalog& catalog = Catalog::standard(), int map_pixels = kVideoMapPixels);

// "out.mp4" -> "out.png".
std::string png_path_for(const std::string& path);

}  // namespace raygate::eval
