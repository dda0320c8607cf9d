// Checkpoints from Python through the C++ reader and writer (train/checkpoint.hpp), so a file
// raygate.save_checkpoint writes is one `raygate eval`, `predict` and `attention` accept:
// same atomic write, checksums, model config, and the same name and shape checks.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <nlohmann/json.hpp>

#include "python/src/bindings.hpp"
#include "train/checkpoint.hpp"
#include "train/model_state.hpp"

namespace raygate::python {
namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

void write_checkpoint(const std::string& path, const std::string& kind, int height, int width,
                      const py::dict& sizes, const std::vector<std::pair<std::string, FloatArray>>& tensors,
                      int epoch, const std::string& train_config_json) {
  as_value_error([&] {
    // The sizes are read back as the CLI reads a checkpoint's model_config, with its checks.
    nlohmann::json config = nlohmann::json::object();
    for (const auto& [key, value] : sizes) config[key.cast<std::string>()] = value.cast<int>();
    const train::ModelKind model_kind = train::parse_model_kind(kind);
    const bool recurrent = train::is_recurrent(model_kind);
    train::Checkpoint c;
    c.model_kind = train::model_kind_name(model_kind);
    c.vocabulary = train::model_vocabulary();
    c.height = height;
    c.width = width;
    c.model_config_json = config.dump();
    const train::ModelConfig m = recurrent ? train::ModelConfig() : train::model_config_of(path, c);
    const train::RecurrentConfig r = recurrent ? train::recurrent_config_of(path, c) : train::RecurrentConfig();
    c.epoch = epoch;
    c.model_config_json = recurrent ? r.to_json() : m.to_json();
    c.train_config_json = train_config_json;
    c.tool_version = RAYGATE_VERSION;
    for (const auto& [name, a] : tensors) {
      train::NamedTensor t{name, {}, {}};
      for (py::ssize_t d = 0; d < a.ndim(); ++d) t.shape.push_back(static_cast<uint64_t>(a.shape(d)));
      t.values.assign(a.data(), a.data() + a.size());
      c.parameters.push_back(std::move(t));
    }
    // The network the CLI will build: every name and shape must fit it.
    if (recurrent) {
      train::RecurrentModel model(r);
      train::load_parameters(path, c, model);
    } else {
      train::Model model(m);
      train::load_parameters(path, c, model);
    }
    train::save_checkpoint(path, c);
    return 0;
  });
}

}  // namespace

void bind_checkpoint(py::module_& m) {
  m.def(
      "check_checkpoint",
      [](const std::string& path) {
        as_value_error([&] {
          if (train::load_checkpoint_header(path).model_kind == train::model_kind_name(train::ModelKind::ga_lstm))
            return train::load_recurrent_model(path) != nullptr;
          return train::load_model(path) != nullptr;
        });
      },
      py::arg("path"), "Loads the checkpoint as the CLI does; ValueError naming the file when it cannot");
  m.def("write_checkpoint", &write_checkpoint, py::arg("path"), py::arg("kind"), py::arg("height"), py::arg("width"),
        py::arg("sizes"), py::arg("tensors"), py::arg("epoch"), py::arg("train_config_json"),
        "Writes a checkpoint of these state_dict tensors after checking them against the C++ network");
}

}  // namespace raygate::python
