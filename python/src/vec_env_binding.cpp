// raygate._core.Games: N episodes stepped at once for raygate.VecEnv. Each step runs the
// games in OpenMP threads with the GIL released and writes stacked numpy arrays; a game that
// ended on the previous step starts its next episode instead (Gymnasium's next-step
// autoreset). Episode indices are handed out in game order before the threads run, so the
// maps played do not depend on thread timing.
#include <omp.h>

#include <exception>
#include <memory>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "python/src/arrays.hpp"
#include "python/src/bindings.hpp"
#include "python/src/game.hpp"

namespace raygate::python {
namespace {

class Games {
 public:
  Games(int n, const EnvConfig& config, Mode mode, Split split, OracleVariant oracle, SeedStream stream, int threads)
      : world_(std::make_unique<GameWorld>(config, mode, split, oracle)), stream_(stream),
        threads_(threads > 0 ? threads : omp_get_num_procs()) {
    if (n <= 0) throw std::invalid_argument("num_envs must be positive, got " + std::to_string(n));
    games_.reserve(n);
    for (int i = 0; i < n; ++i) games_.emplace_back(*world_);
    pending_reset_.assign(n, 0);
  }

  // Every game starts episode `first_index + i` of `run_seed` (the next ones follow on).
  py::dict reset(uint64_t run_seed, uint64_t first_index) {
    const int n = size();
    episode_seed(stream_, run_seed, first_index + n - 1);  // throws for a bad seed or index
    run_seed_ = run_seed;
    next_index_ = first_index + n;
    std::vector<uint64_t> seeds(n);
    for (int i = 0; i < n; ++i) seeds[i] = episode_seed(stream_, run_seed, first_index + i);
    std::vector<int8_t> all(n, 1);
    return advance(nullptr, seeds, all);
  }

  // actions: one per game, 0..2; ignored for the games that start a new episode now.
  py::dict step(py::array_t<int64_t, py::array::c_style | py::array::forcecast> actions) {
    const int n = size();
    if (run_seed_ < 0) throw std::logic_error("step() before reset(): call reset() first");
    if (actions.ndim() != 1 || actions.shape(0) != n)
      throw std::invalid_argument("actions must be a 1-d array of " + std::to_string(n) + " actions, got shape (" +
                                  shape_text(actions) + ")");
    const int64_t* a = actions.data();
    for (int i = 0; i < n; ++i)
      if (!pending_reset_[i]) action_from_int(a[i]);  // one clear error before any game moves
    std::vector<uint64_t> seeds(n, 0);
    for (int i = 0; i < n; ++i)
      if (pending_reset_[i]) seeds[i] = episode_seed(stream_, static_cast<uint64_t>(run_seed_), next_index_++);
    return advance(a, seeds, pending_reset_);
  }

  int size() const { return static_cast<int>(games_.size()); }
  const GameWorld& world() const { return *world_; }
  const std::vector<Game>& games() const { return games_; }

 private:
  static std::string shape_text(const py::array& a) {
    std::string s;
    for (py::ssize_t d = 0; d < a.ndim(); ++d) s += (d ? ", " : "") + std::to_string(a.shape(d));
    return s;
  }

  // Resets the games marked in `restart` (to seeds[i]) and steps the others by actions[i].
  py::dict advance(const int64_t* actions, const std::vector<uint64_t>& seeds, std::vector<int8_t> restart) {
    const int n = size();
    const EnvConfig& c = world_->config;
    auto images = pixel_array({n, c.height, c.width, 3});
    py::array_t<double> rewards(n);
    py::array_t<bool> terminated(n), truncated(n);
    py::array_t<int64_t> oracle(n), steps(n);
    py::array_t<uint64_t> episode_seeds(n);
    uint8_t* img = images.mutable_data();
    double* r = rewards.mutable_data();
    bool *term = terminated.mutable_data(), *trunc = truncated.mutable_data();
    int64_t *act = oracle.mutable_data(), *st = steps.mutable_data();
    uint64_t* es = episode_seeds.mutable_data();
    const size_t frame = world_->renderer.frame_bytes();
    std::exception_ptr error;  // an exception must not leave an OpenMP region: rethrown after it
    {
      py::gil_scoped_release free_python;
#pragma omp parallel for num_threads(threads_) schedule(dynamic, 1)
      for (int i = 0; i < n; ++i) try {
        Game& g = games_[i];
        if (restart[i]) {
          g.reset(seeds[i]);
          r[i] = 0;
        } else {
          r[i] = g.step(static_cast<Action>(actions[i]));
        }
        term[i] = g.terminated();
        trunc[i] = g.truncated();
        act[i] = g.state().done() ? -1 : static_cast<int64_t>(g.oracle_action());
        st[i] = g.state().steps;
        es[i] = g.episode().seed;
        g.draw(img + i * frame);
      } catch (...) {
#pragma omp critical(raygate_games_error)
        if (!error) error = std::current_exception();
      }
    }
    if (error) std::rethrow_exception(error);
    py::list instructions, tokens, outcomes;
    py::array_t<bool> has_outcome(n);
    py::array_t<int64_t> instruction_ids(n);
    for (int i = 0; i < n; ++i) {
      const Instruction& in = Catalog::standard().instruction(games_[i].episode().instruction_id);
      instructions.append(in.text);
      tokens.append(token_array(in.tokens));
      const bool done = games_[i].state().done();
      outcomes.append(done ? py::object(py::str(to_string(games_[i].state().outcome))) : py::object(py::none()));
      has_outcome.mutable_data()[i] = done;
      instruction_ids.mutable_data()[i] = in.id;
      pending_reset_[i] = done;
    }
    py::dict out;
    out["image"] = images;
    out["instruction"] = py::tuple(instructions);
    out["tokens"] = py::tuple(tokens);
    out["reward"] = rewards;
    out["terminated"] = terminated;
    out["truncated"] = truncated;
    out["oracle_action"] = oracle;
    out["steps"] = steps;
    out["episode_seed"] = episode_seeds;
    out["instruction_id"] = instruction_ids;
    out["outcome"] = outcomes;
    out["has_outcome"] = has_outcome;
    py::array_t<bool> started(n);
    for (int i = 0; i < n; ++i) started.mutable_data()[i] = restart[i] != 0;
    out["started"] = started;
    return out;
  }

  std::unique_ptr<GameWorld> world_;
  SeedStream stream_;
  int threads_;
  std::vector<Game> games_;
  std::vector<int8_t> pending_reset_;  // ended on the last step: starts anew on the next
  int64_t run_seed_ = -1;
  uint64_t next_index_ = 0;
};

}  // namespace

void bind_vec_env(py::module_& m) {
  py::class_<Games>(m, "Games", "N raygate episodes stepped at once (raygate.VecEnv wraps it).")
      .def(py::init([](int n, const std::string& config_json, const std::string& mode, const std::string& split,
                       const std::string& oracle, const std::string& stream, int threads) {
             if (threads < 0) throw std::invalid_argument("threads must be >= 0 (0 = all cores), got " + std::to_string(threads));
             return std::make_unique<Games>(n, env_config_of(config_json), mode_of(mode), split_of(split),
                                            oracle_of(oracle), stream_of_name(stream), threads);
           }),
           py::arg("num_envs"), py::arg("config_json"), py::arg("mode"), py::arg("split"), py::arg("oracle"),
           py::arg("stream"), py::arg("threads") = 0)
      .def("reset", &Games::reset, py::arg("run_seed"), py::arg("first_index") = 0)
      .def("step", &Games::step, py::arg("actions"))
      .def_property_readonly("num_envs", &Games::size)
      .def_property_readonly("width", [](const Games& g) { return g.world().config.width; })
      .def_property_readonly("height", [](const Games& g) { return g.world().config.height; });
}

}  // namespace raygate::python
