// MP4 through the plugin (eval/mp4_plugin.hpp), or a PNG strip of tiles.
#include "eval/video.hpp"

#include <filesystem>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "base/atomic_file.hpp"
#include "eval/image_file.hpp"
#include "eval/mp4_plugin.hpp"
#include "generator/map_view.hpp"

namespace raygate::eval {
namespace {
bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
}  // namespace

// The video goes to a temporary sibling ending in .mp4 (OpenCV picks the container by the
// ending) and is moved over the final name at close.
struct FrameSink::Writer {
  std::unique_ptr<Mp4Video> video;
  std::string temporary;
  ~Writer() {
    video.reset();
    std::error_code ec;
    if (!temporary.empty()) std::filesystem::remove(temporary, ec);
  }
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
    writer_->temporary = temporary_path(path) + ".mp4";
    if (std::filesystem::is_directory(path))  // a folder under the name could not be replaced at close
      why_fell_back_ = path + " is a folder";
    else
      writer_->video = Mp4Video::open(writer_->temporary, fps, frame_size, &why_fell_back_);
    if (!writer_->video) {  // no plugin, no encoder or no writable path: keep the frames as a strip instead
      writer_.reset();
      fell_back_ = true;
      path_ = png_path_for(path);
    }
  } else if (!ends_with(path, ".png")) {
    throw std::invalid_argument("video path must end in .mp4 or .png: " + path);
  }
}

FrameSink::~FrameSink() = default;

void FrameSink::add(const cv::Mat& frame) {
  if (closed_) throw std::logic_error("video " + path_ + " is already closed");
  if (frame.type() != CV_8UC3 || frame.size() != size_)
    throw std::invalid_argument("video frame must be " + std::to_string(size_.width) + "x" +
                                std::to_string(size_.height) + " BGR");
  if (writer_) writer_->video->write(frame);
  else strip_.push_back(frame.clone());
  ++frames_;
}

VideoResult FrameSink::close() {
  if (closed_) throw std::logic_error("video " + path_ + " is already closed");
  closed_ = true;
  VideoResult r{path_, writer_ ? "mp4" : "png", frames_, fell_back_, why_fell_back_};
  if (writer_) {
    writer_->video.reset();
    const std::string temporary = std::exchange(writer_->temporary, "");
    writer_.reset();
    if (!std::filesystem::exists(temporary)) throw std::runtime_error("cannot write video " + path_);
    commit_file(temporary, path_);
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
  write_image(path_, canvas);
  strip_.clear();
  return r;
}

// ---------------------------------------------------------------------------------------
// Episode recordings.

namespace {
constexpr double kFramesPerSecond = 3;

const char* outcome_text(Outcome o) {
  switch (o) {
    case Outcome::Success: return "SUCCESS";
    case Outcome::WrongObject: return "FAILURE: wrong object";
    case Outcome::Timeout: return "FAILURE: timeout";
    default: return "running";
  }
}
const char* action_text(Action a) {
  switch (a) {
    case Action::TurnLeft: return "turn left";
    case Action::TurnRight: return "turn right";
    default: return "forward";
  }
}
}  // namespace

cv::Mat compose_state(const EnvConfig& config, const Episode& episode, const uint8_t* rgb,
                      const std::vector<Pose>& trajectory, const std::string& caption, const Catalog& catalog,
                      int map_pixels) {
  const cv::Mat frame = frame_to_bgr(rgb, config.width, config.height);
  const cv::Mat map = draw_map(config, episode, trajectory.back(), &trajectory, map_pixels, catalog);
  return with_caption(side_by_side(frame, map), caption);
}

EpisodeRecorder::EpisodeRecorder(const std::string& path, const EnvConfig& config, int max_episodes,
                                 const Catalog& catalog)
    : path_(path), config_(config), max_episodes_(max_episodes), catalog_(&catalog), renderer_(config, catalog) {
  if (max_episodes < 1) throw std::invalid_argument("video needs at least one episode");
  if (!ends_with(path, ".mp4") && !ends_with(path, ".png"))
    throw std::invalid_argument("video path must end in .mp4 or .png: " + path);
}

EpisodeRecorder::~EpisodeRecorder() = default;

void EpisodeRecorder::add(const cv::Mat& composed) {
  if (!sink_)
    sink_ = std::make_unique<FrameSink>(path_, composed.size(), kFramesPerSecond, 4);
  sink_->add(composed);
}

void EpisodeRecorder::consume(EpisodeTrace&& trace) {
  if (episodes_ >= max_episodes_) return;
  if (trace.frame_bytes == 0 || !trace.frames)
    throw std::logic_error("video: the rollout recorded no raw frames (record_frames without compression)");
  ++episodes_;
  const Instruction& in = catalog_->instruction(trace.episode.instruction_id);
  const std::string head = "episode " + std::to_string(episodes_) + ": " + in.text +
                           (in.split == Split::Test ? " (zero-shot)" : "");
  std::vector<Pose> path;
  for (size_t s = 0; s < trace.steps.size(); ++s) {
    path.push_back(trace.steps[s].pose);
    add(compose_state(config_, trace.episode, trace.frame(s), path,
                      head + "  |  step " + std::to_string(s + 1) + ": " + action_text(trace.steps[s].action),
                      *catalog_));
  }
  // The final state: where the last action led, with the outcome.
  path.push_back(trace.final_state.pose);
  std::vector<uint8_t> last(renderer_.frame_bytes());
  renderer_.render(trace.episode, trace.final_state.pose, last.data());
  add(compose_state(config_, trace.episode, last.data(), path,
                    head + "  |  " + outcome_text(trace.final_state.outcome) + " after " +
                        std::to_string(trace.final_state.steps) + " steps",
                    *catalog_));
}

VideoResult EpisodeRecorder::close() {
  if (!sink_) throw std::runtime_error("video " + path_ + ": no episode was recorded");
  return sink_->close();
}

}  // namespace raygate::eval
