// `raygate render`: one episode's first-person frame beside its bird's-eye map, as a PNG.
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "app/command.hpp"
#include "eval/image_file.hpp"
#include "generator/episode.hpp"
#include "generator/map_view.hpp"
#include "generator/renderer.hpp"
#include "generator/seeds.hpp"
#include "generator/world.hpp"

namespace raygate::app {
namespace {

Action parse_action(char c) {
  switch (c) {
    case 'F': case 'f': return Action::Forward;
    case 'L': case 'l': return Action::TurnLeft;
    case 'R': case 'r': return Action::TurnRight;
  }
  throw std::runtime_error(std::string("--step-actions: unknown action '") + c + "' (expected F, L or R)");
}

struct RenderOptions {
  std::string mode = "easy", split = "train", actions, out, frame_out;
  uint64_t seed = 0;
  int width = 0, height = 0, map_size = 0;
  bool all_objects = false;
};

// Every object of the catalog, five per frame, straight ahead at 100 units from an agent
// facing +x, enlarged 2x, each named beneath: a picture of what the network has to tell apart.
cv::Mat object_gallery(const EnvConfig& config, const Catalog& catalog) {
  const Renderer renderer(config, catalog);
  const Pose pose{60, config.room_size / 2, 0};
  const double distance = 100, spacing = 45, scale = 2;
  const double focal = 0.5 * config.width / std::tan(config.fov_degrees * 3.14159265358979323846 / 360);
  std::vector<cv::Mat> rows;
  std::vector<uint8_t> rgb(renderer.frame_bytes());
  const int n = static_cast<int>(catalog.objects().size());
  for (int first = 0; first < n; first += kObjectsPerEpisode) {
    Episode e;
    for (int i = 0; i < kObjectsPerEpisode; ++i)  // unused slots behind the agent: not drawn
      e.objects[i] = first + i < n ? Placement{first + i, pose.x + distance, pose.y + (2 - i) * spacing}
                                   : Placement{0, pose.x - 40, pose.y};
    renderer.render(e, pose, rgb.data());
    cv::Mat frame;
    cv::resize(frame_to_bgr(rgb.data(), config.width, config.height), frame, cv::Size(), scale, scale, cv::INTER_NEAREST);
    cv::Mat labels(44, frame.cols, CV_8UC3, cv::Scalar(24, 24, 26));
    for (int i = 0; i < kObjectsPerEpisode && first + i < n; ++i) {
      const std::string& name = catalog.object(first + i).name;
      const size_t cut = name.rfind(' ');
      const std::string lines[2] = {cut == std::string::npos ? "" : name.substr(0, cut), name.substr(cut + 1)};
      const double cx = scale * (0.5 * config.width + (i - 2) * spacing * focal / distance);
      for (int l = 0; l < 2; ++l) {
        int base = 0;
        const cv::Size ts = cv::getTextSize(lines[l], cv::FONT_HERSHEY_SIMPLEX, 0.42, 1, &base);
        cv::putText(labels, lines[l], cv::Point(static_cast<int>(cx - ts.width / 2.0), 17 + 19 * l),
                    cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar(235, 235, 235), 1, cv::LINE_AA);
      }
    }
    rows.push_back(frame);
    rows.push_back(labels);
  }
  cv::Mat out;
  cv::vconcat(rows, out);
  return out;
}

void run(const RenderOptions& o) {
  EnvConfig config;
  if (o.width) config.width = o.width;
  if (o.height) config.height = o.height;
  config.validate();
  if (o.all_objects) {
    eval::write_image(o.out, object_gallery(config, Catalog::standard()));
    std::printf("wrote %s (all %zu objects)\n", o.out.c_str(), Catalog::standard().objects().size());
    return;
  }
  const Mode mode = parse_mode(o.mode);
  const Split split = parse_split(o.split);
  const Catalog& catalog = Catalog::standard();
  const Episode episode = make_episode(config, mode, split, episode_seed(SeedStream::Train, o.seed, 0));

  std::vector<Action> actions;
  for (char c : o.actions) actions.push_back(parse_action(c));
  AgentState state = initial_state(episode);
  std::vector<Pose> trajectory{state.pose};
  for (const Action a : actions) {
    if (state.done()) break;
    step(config, episode, state, a);
    trajectory.push_back(state.pose);
  }

  const Renderer renderer(config, catalog);
  std::vector<uint8_t> rgb(renderer.frame_bytes());
  renderer.render(episode, state.pose, rgb.data());
  const cv::Mat frame = frame_to_bgr(rgb.data(), config.width, config.height);
  if (!o.frame_out.empty()) eval::write_image(o.frame_out, frame);

  const int map_size = o.map_size ? o.map_size : std::max(256, 3 * config.height);
  const cv::Mat map = draw_map(config, episode, state.pose, o.actions.empty() ? nullptr : &trajectory, map_size, catalog);
  std::string caption = "\"" + catalog.instruction(episode.instruction_id).text + "\"   " + to_string(mode) + ", " +
                        to_string(split) + ", seed " + std::to_string(o.seed);
  if (!o.actions.empty())
    caption += ", after " + std::to_string(state.steps) + " actions: " + to_string(state.outcome);
  eval::write_image(o.out, with_caption(side_by_side(frame, map), caption));
  std::printf("wrote %s (%s)\n", o.out.c_str(), catalog.instruction(episode.instruction_id).text.c_str());
}

void add_render(CLI::App& root) {
  auto* cmd = root.add_subcommand("render", "Render an episode's first-person frame beside its bird's-eye map (PNG)");
  auto o = std::make_shared<RenderOptions>();
  cmd->add_option("--mode", o->mode, "Episode mode")->check(CLI::IsMember({"easy", "medium", "hard"}))->capture_default_str();
  cmd->add_option("--seed", o->seed, "Run seed: the episode is index 0 of the train seed stream for it")
      ->capture_default_str()->check(CLI::Range(uint64_t{0}, uint64_t{0xFFFFFFFF}));
  cmd->add_option("--split", o->split, "Instruction split")->check(CLI::IsMember({"train", "test"}))->capture_default_str();
  cmd->add_option("--width", o->width, "Frame width in pixels (default: the config's, 300)")->check(CLI::Range(8, 4096));
  cmd->add_option("--height", o->height, "Frame height in pixels (default: the config's, 168)")->check(CLI::Range(8, 4096));
  cmd->add_option("--step-actions", o->actions,
                  "Actions to take before rendering, e.g. FFLR (F forward, L turn left, R turn right); the map shows the path");
  cmd->add_option("--map-size", o->map_size, "Map size in pixels (default: 3 x frame height)")->check(CLI::Range(64, 8192));
  cmd->add_option("--frame-out", o->frame_out, "Also write the bare frame at its native size to this PNG");
  cmd->add_flag("--all-objects", o->all_objects,
                "Instead of an episode: every object of the catalog, five per frame at 100 units, named beneath");
  cmd->add_option("--out", o->out, "Output PNG")->required();
  cmd->callback([o] { run(*o); });
}

}  // namespace

RAYGATE_COMMAND("render", add_render);

}  // namespace raygate::app
