// The catalog and seed streams as Python sees them: what the spaces and seeding of
// raygate.Env are built from.
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "eval/accuracy.hpp"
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
      "episode_seed_parts",
      [](uint64_t seed) {
        const EpisodeSeedParts p = as_value_error([&] { return episode_seed_parts(seed); });
        return py::make_tuple(to_string(p.stream), p.run_seed, p.index);
      },
      py::arg("seed"), "(stream, run_seed, index) of an episode seed: episode_seed's inverse");
  m.def(
      "choose_actions",
      [](py::array_t<float, py::array::c_style | py::array::forcecast> probabilities,
         py::array_t<uint64_t, py::array::c_style | py::array::forcecast> episode_seeds,
         py::array_t<int64_t, py::array::c_style | py::array::forcecast> steps, const std::string& actions) {
        const train::ActionChoice choice = as_value_error([&] { return train::parse_action_choice(actions); });
        if (probabilities.ndim() != 2 || episode_seeds.ndim() != 1 || steps.ndim() != 1 ||
            episode_seeds.shape(0) != probabilities.shape(0) || steps.shape(0) != probabilities.shape(0))
          throw std::invalid_argument("choose_actions needs probabilities [B, A] and B episode seeds and steps");
        const py::ssize_t n = probabilities.shape(0);
        const int classes = static_cast<int>(probabilities.shape(1));
        py::array_t<int64_t> out(n);
        for (py::ssize_t i = 0; i < n; ++i)
          out.mutable_data()[i] = train::choose_action(probabilities.data() + i * classes, classes, choice,
                                                       episode_seeds.data()[i], static_cast<int>(steps.data()[i]));
        return out;
      },
      py::arg("probabilities"), py::arg("episode_seeds"), py::arg("steps"), py::arg("actions"),
      "The actions `raygate eval --actions greedy|sample` takes from these probabilities in these states");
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
