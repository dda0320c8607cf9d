// raygate._core.Game: one episode at a time for raygate.Env (python/raygate/env.py, which
// adds Gymnasium's spaces, seeding and info). Frames are numpy arrays the renderer wrote into.
#include <memory>
#include <string>

#include <nlohmann/json.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "eval/video.hpp"
#include "generator/catalog.hpp"
#include "python/src/arrays.hpp"
#include "python/src/bindings.hpp"
#include "python/src/game.hpp"

namespace raygate::python {
namespace {

// A Game with the world it plays in (one world per Env).
class SingleGame {
 public:
  SingleGame(const EnvConfig& config, Mode mode, Split split, OracleVariant oracle)
      : world_(std::make_unique<GameWorld>(config, mode, split, oracle)), game_(*world_) {}

  py::array_t<uint8_t> reset(uint64_t episode_seed) {
    game_.reset(episode_seed);
    return frame();
  }

  py::tuple step(long long action) {
    const Action a = action_from_int(action);
    const float reward = game_.step(a);
    return py::make_tuple(frame(), reward, game_.terminated(), game_.truncated());
  }

  py::array_t<uint8_t> frame() const {
    require_started();
    auto rgb = pixel_array({world_->config.height, world_->config.width, 3});
    game_.draw(rgb.mutable_data());
    return rgb;
  }

  // The frame enlarged beside the bird's-eye map with the path so far, instruction captioned.
  py::array_t<uint8_t> render_map(int map_size) const {
    require_started();
    const EnvConfig& c = world_->config;
    std::vector<uint8_t> rgb(world_->renderer.frame_bytes());
    game_.draw(rgb.data());
    const AgentState& s = game_.state();
    std::string caption = "\"" + instruction().text + "\"   step " + std::to_string(s.steps);
    if (s.done()) caption += std::string(": ") + to_string(s.outcome);
    return rgb_array_of(eval::compose_state(c, game_.episode(), rgb.data(), game_.trajectory(), caption,
                                            Catalog::standard(), map_size > 0 ? map_size : std::max(256, 3 * c.height)));
  }

  int oracle_action() const {
    require_started();
    if (game_.state().done()) return -1;
    return static_cast<int>(game_.oracle_action());
  }
  const Instruction& instruction() const {
    require_started();
    return Catalog::standard().instruction(game_.episode().instruction_id);
  }
  const Game& game() const { return game_; }
  const GameWorld& world() const { return *world_; }

 private:
  void require_started() const {
    if (!game_.started()) throw std::logic_error("no episode yet: call reset() first");
  }
  std::unique_ptr<GameWorld> world_;
  Game game_;
};

}  // namespace

void bind_env(py::module_& m) {
  py::class_<SingleGame>(m, "Game", "One raygate episode at a time (raygate.Env wraps it).")
      .def(py::init([](const std::string& config_json, const std::string& mode, const std::string& split,
                       const std::string& oracle) {
             return std::make_unique<SingleGame>(env_config_of(config_json), mode_of(mode), split_of(split),
                                                 oracle_of(oracle));
           }),
           py::arg("config_json"), py::arg("mode"), py::arg("split"), py::arg("oracle"))
      .def("reset", &SingleGame::reset, py::arg("episode_seed"), "New episode on this seed's map; returns the frame")
      .def("step", &SingleGame::step, py::arg("action"), "-> (frame, reward, terminated, truncated)")
      .def("frame", &SingleGame::frame)
      .def("render_map", &SingleGame::render_map, py::arg("map_size") = 0)
      .def("oracle_action", &SingleGame::oracle_action, "The oracle's action for the current state (-1 when done)")
      .def_property_readonly("instruction", [](const SingleGame& g) { return g.instruction().text; })
      .def_property_readonly("instruction_id", [](const SingleGame& g) { return g.instruction().id; })
      .def_property_readonly("tokens", [](const SingleGame& g) { return token_array(g.instruction().tokens); })
      .def_property_readonly("episode_seed", [](const SingleGame& g) { return g.game().episode().seed; })
      .def_property_readonly("steps", [](const SingleGame& g) { return g.game().state().steps; })
      .def_property_readonly("outcome", [](const SingleGame& g) { return std::string(to_string(g.game().state().outcome)); })
      .def_property_readonly("target_object", [](const SingleGame& g) {
        return Catalog::standard().object(g.game().episode().target().object_id).name;
      })
      .def_property_readonly("width", [](const SingleGame& g) { return g.world().config.width; })
      .def_property_readonly("height", [](const SingleGame& g) { return g.world().config.height; })
      .def_property_readonly("max_steps", [](const SingleGame& g) { return g.world().config.max_steps; });
}

}  // namespace raygate::python
