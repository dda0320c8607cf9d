// `raygate render`: one episode's first-person frame beside its bird's-eye map, as a PNG.
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "app/command.hpp"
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

void write_png(const std::string& path, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) throw std::runtime_error("cannot write image '" + path + "'");
}

struct RenderOptions {
  std::string mode = "easy", split = "train", actions, out, frame_out;
  uint64_t seed = 0;
  int width = 0, height = 0, map_size = 0;
};

void run(const RenderOptions& o) {
  EnvConfig config;
  if (o.width) config.width = o.width;
  if (o.height) config.height = o.height;
  config.validate();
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
  if (!o.frame_out.empty()) write_png(o.frame_out, frame);

  const int map_size = o.map_size ? o.map_size : std::max(256, 3 * config.height);
  const cv::Mat map = draw_map(config, episode, state.pose, o.actions.empty() ? nullptr : &trajectory, map_size, catalog);
  std::string caption = "\"" + catalog.instruction(episode.instruction_id).text + "\"   " + to_string(mode) + ", " +
                        to_string(split) + ", seed " + std::to_string(o.seed);
  if (!o.actions.empty())
    caption += ", after " + std::to_string(state.steps) + " actions: " + to_string(state.outcome);
  write_png(o.out, with_caption(side_by_side(frame, map), caption));
  std::printf("wrote %s (%s)\n", o.out.c_str(), catalog.instruction(episode.instruction_id).text.c_str());
}

void add_render(CLI::App& root) {
  auto* cmd = root.add_subcommand("render", "Render an episode's first-person frame beside its bird's-eye map (PNG)");
  auto o = std::make_shared<RenderOptions>();
  cmd->add_option("--mode", o->mode, "Episode mode")->check(CLI::IsMember({"easy", "medium", "hard"}))->capture_default_str();
  cmd->add_option("--seed", o->seed, "Run seed: the episode is index 0 of the train seed stream for it")->required();
  cmd->add_option("--split", o->split, "Instruction split")->check(CLI::IsMember({"train", "test"}))->capture_default_str();
  cmd->add_option("--width", o->width, "Frame width in pixels (default: the config's, 300)")->check(CLI::Range(8, 4096));
  cmd->add_option("--height", o->height, "Frame height in pixels (default: the config's, 168)")->check(CLI::Range(8, 4096));
  cmd->add_option("--step-actions", o->actions,
                  "Actions to take before rendering, e.g. FFLR (F forward, L turn left, R turn right); the map shows the path");
  cmd->add_option("--map-size", o->map_size, "Map size in pixels (default: 3 x frame height)")->check(CLI::Range(64, 8192));
  cmd->add_option("--frame-out", o->frame_out, "Also write the bare frame at its native size to this PNG");
  cmd->add_option("--out", o->out, "Output PNG")->required();
  cmd->callback([o] { run(*o); });
}

}  // namespace

RAYGATE_COMMAND("render", add_render);

}  // namespace raygate::app
