// The catalog and seed streams as Python sees them: what the spaces and seeding of
// raygate.Env are built from.
#include <nlohmann/json.hpp>
#include <pybind11/stl.h>

#include "eval/accuracy.hpp"
#include "generator/random.hpp"
#include "python/src/bindings.hpp"
#include "train/learned_policy.hpp"

namespace raygate::python {

void bind_catalog(py::module_& m) {
  m.def("vocabulary", [] { return Catalog::standard().vocabulary(); }, "Token id -> word");
  m.def(
      "instructions",
      [](const std::string& split) {
        std::vector<std::string> out;
        for (int id : Catalog::standard().instructions_of(split_of(split)))
          out.push_back(Catalog::standard().instruction(id).text);
        return out;
      },
      py::arg("split"), "The instruction texts of a split, in id order");
  m.def(
      "episode_seed",
      [](const std::string& stream, uint64_t run_seed, uint64_t index) {
        return episode_seed(stream_of_name(stream), run_seed, index);
      },
      py::arg("stream"), py::arg("run_seed"), py::arg("index"),
      "stream << 56 | run_seed << 24 | index, as the CLI derives its maps");
  m.def(
      "action_coin", [](uint64_t seed, int step) { return step_coin(seed, step, train::kActionCoinSalt); },
      py::arg("episode_seed"), py::arg("step"),
      "The coin in [0, 1) `raygate eval --actions sample` draws the action of this state with");
  m.def(
      "wilson_interval",
      [](uint64_t successes, uint64_t trials) {
        const Interval i = wilson_interval(successes, trials);
        return std::pair{i.low, i.high};
      },
      py::arg("successes"), py::arg("trials"), "95% Wilson score interval, as raygate eval reports it");
  m.def("default_config", [] { return EnvConfig{}.to_json().dump(); }, "EnvConfig defaults as JSON text");
  m.attr("max_episodes_per_run") = kMaxEpisodesPerRun;
}

}  // namespace raygate::python
