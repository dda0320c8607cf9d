#include "train/checkpoint.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <cstdio>
#include <cstring>

#include <nlohmann/json.hpp>

#include "base/atomic_file.hpp"
#include "base/fnv1a.hpp"
#include "dataset/hdf5_file.hpp"

namespace raygate::train {
namespace {

namespace h5 = dataset::h5;

// FNV-1a over the tensor's bytes: detects a flipped bit in a stored tensor.
uint64_t checksum(const std::vector<float>& v) { return fnv1a(v.data(), v.size() * sizeof(float)); }

std::string shape_text(const std::vector<uint64_t>& s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? "," : "") + std::to_string(s[i]);
  return out + "]";
}

void write_tensor(const h5::File& f, const std::string& dataset, const NamedTensor& t) {
  if (t.values.size() != t.size())
    f.fail("tensor " + t.name + " has " + std::to_string(t.values.size()) + " values for shape " + shape_text(t.shape));
  f.write_float(dataset, t.shape, t.values.data());
  const h5::Id ds = f.open_dataset(dataset);
  f.write_uint64_attr(ds.get(), "fnv1a64", checksum(t.values));
}

NamedTensor read_tensor(const h5::File& f, const std::string& dataset, const std::string& name) {
  NamedTensor t;
  t.name = name;
  t.values = f.read_float(dataset, &t.shape);
  const h5::Id ds = f.open_dataset(dataset);
  if (f.has_attr(ds.get(), "fnv1a64") && f.read_uint64_attr(ds.get(), "fnv1a64") != checksum(t.values))
    f.fail("tensor " + dataset + " fails its checksum (the file is corrupt)");
  return t;
}

std::string dataset_path(const std::string& group, const std::string& name) { return group + "/" + name; }

void write_all(const h5::File& f, const Checkpoint& c) {
  const hid_t root = f.id();
  f.write_int_attr(root, "format_version", c.format_version);
  f.write_string_attr(root, "model_kind", c.model_kind);
  f.write_string_attr(root, "vocabulary", nlohmann::json(c.vocabulary).dump());
  f.write_int_attr(root, "image_height", c.height);
  f.write_int_attr(root, "image_width", c.width);
  f.write_int_attr(root, "epoch", c.epoch);
  f.write_string_attr(root, "model_config", c.model_config_json);
  f.write_string_attr(root, "train_config", c.train_config_json);
  f.write_string_attr(root, "trainer_state", c.trainer_state_json);
  f.write_string_attr(root, "tool_version", c.tool_version);
  // state_dict order, since HDF5 lists names alphabetically.
  nlohmann::json order = nlohmann::json::array();
  for (const auto& t : c.parameters) {
    write_tensor(f, t.name, t);
    order.push_back(t.name);
  }
  f.write_string_attr(root, "parameter_order", order.dump());
  const h5::Id group = f.create_group("optimizer");
  f.write_string_attr(group.get(), "state", c.optimizer_json);
  for (const auto& [kind, tensors] : c.optimizer)
    for (const auto& t : tensors) write_tensor(f, dataset_path("optimizer/" + kind, t.name), t);
}

Checkpoint read_header(const h5::File& f) {
  Checkpoint c;
  const hid_t root = f.id();
  if (!f.has_attr(root, "format_version") || !f.has_attr(root, "model_kind"))
    f.fail("not a raygate checkpoint (no format_version/model_kind attributes)");
  c.format_version = static_cast<int>(f.read_int_attr(root, "format_version"));
  if (c.format_version > kCheckpointFormatVersion)
    f.fail("checkpoint format version " + std::to_string(c.format_version) + " is newer than this raygate reads (" +
           std::to_string(kCheckpointFormatVersion) + ")");
  if (c.format_version < 1) f.fail("bad checkpoint format version " + std::to_string(c.format_version));
  c.model_kind = f.read_string_attr(root, "model_kind");
  try {
    c.vocabulary = nlohmann::json::parse(f.read_string_attr(root, "vocabulary")).get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception&) {
    f.fail("attribute 'vocabulary' is not a JSON list of words");
  }
  c.height = static_cast<int>(f.read_int_attr(root, "image_height"));
  c.width = static_cast<int>(f.read_int_attr(root, "image_width"));
  c.epoch = static_cast<int>(f.read_int_attr(root, "epoch"));
  c.model_config_json = f.read_string_attr(root, "model_config");
  c.train_config_json = f.read_string_attr(root, "train_config");
  c.trainer_state_json = f.read_string_attr(root, "trainer_state");
  if (f.has_attr(root, "tool_version")) c.tool_version = f.read_string_attr(root, "tool_version");
  for (const std::string* j : {&c.model_config_json, &c.train_config_json, &c.trainer_state_json})
    if (!nlohmann::json::accept(*j)) f.fail("a config attribute is not valid JSON");
  return c;
}

Checkpoint read_all(const h5::File& f) {
  Checkpoint c = read_header(f);
  std::vector<std::string> names;
  if (f.has_attr(f.id(), "parameter_order")) {
    try {
      names = nlohmann::json::parse(f.read_string_attr(f.id(), "parameter_order")).get<std::vector<std::string>>();
    } catch (const nlohmann::json::exception&) {
      f.fail("attribute 'parameter_order' is not a JSON list of names");
    }
  } else {
    names = f.dataset_names("/");  // written by another tool: take what is there
  }
  for (const auto& name : names) c.parameters.push_back(read_tensor(f, name, name));
  if (f.exists("optimizer")) {
    const h5::Id group = f.open_group("optimizer");
    if (f.has_attr(group.get(), "state")) c.optimizer_json = f.read_string_attr(group.get(), "state");
    if (!nlohmann::json::accept(c.optimizer_json)) f.fail("attribute /optimizer/state is not valid JSON");
    for (const auto& kind : f.group_names("optimizer")) {
      auto& list = c.optimizer[kind];
      const std::string group_path = "optimizer/" + kind;
      // Same order as the parameters where the names agree, then anything else.
      std::vector<std::string> present = f.dataset_names(group_path);
      for (const auto& name : names)
        if (std::find(present.begin(), present.end(), name) != present.end())
          list.push_back(read_tensor(f, dataset_path(group_path, name), name));
      for (const auto& name : present)
        if (std::find(names.begin(), names.end(), name) == names.end())
          list.push_back(read_tensor(f, dataset_path(group_path, name), name));
    }
  }
  return c;
}

}  // namespace

size_t NamedTensor::size() const {
  size_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

const NamedTensor* Checkpoint::find(const std::string& name) const {
  for (const auto& t : parameters)
    if (t.name == name) return &t;
  return nullptr;
}

namespace {

// Temporaries `<path>.tmp-<pid>` left by a writer that was killed: removed when that
// process no longer exists (another live writer's file is left alone).
void remove_stale_temporaries(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string prefix = target.filename().string() + ".tmp-";
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string pid_text = name.substr(prefix.size());
    if (pid_text.empty() || pid_text.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(pid_text));
    if (pid != getpid() && kill(pid, 0) != 0 && errno == ESRCH) fs::remove(entry.path(), ec);
  }
}

}  // namespace

void save_checkpoint(const std::string& path, const Checkpoint& ckpt) {
  remove_stale_temporaries(path);
  const std::string tmp = temporary_path(path);
  try {
    replace_file(path, [&](const std::string& temporary) {
      h5::File f = h5::File::create(temporary);
      write_all(f, ckpt);
      f.close();
    });
  } catch (const std::exception& e) {
    // Name the final path: that is the file the user asked for.
    std::string msg = e.what();
    if (msg.rfind(tmp, 0) == 0) msg = path + msg.substr(tmp.size());
    throw CheckpointError(msg);
  }
}

Checkpoint load_checkpoint(const std::string& path) {
  try {
    h5::File f = h5::File::open_read(path);
    Checkpoint c = read_all(f);
    if (c.parameters.empty()) f.fail("checkpoint holds no tensors");
    return c;
  } catch (const CheckpointError&) {
    throw;
  } catch (const std::exception& e) {
    throw CheckpointError(e.what());
  }
}

Checkpoint load_checkpoint_header(const std::string& path) {
  try {
    h5::File f = h5::File::open_read(path);
    return read_header(f);
  } catch (const CheckpointError&) {
    throw;
  } catch (const std::exception& e) {
    throw CheckpointError(e.what());
  }
}

void require_model_kind(const std::string& path, const Checkpoint& ckpt, const std::string& kind) {
  if (ckpt.model_kind != kind)
    throw CheckpointError(path + ": checkpoint is a " + ckpt.model_kind + " model, expected " + kind);
}

void require_image_size(const std::string& path, const Checkpoint& ckpt, int height, int width) {
  if (ckpt.height != height || ckpt.width != width)
    throw CheckpointError(path + ": checkpoint image size " + std::to_string(ckpt.height) + "x" +
                          std::to_string(ckpt.width) + ", data is " + std::to_string(height) + "x" +
                          std::to_string(width));
}

}  // namespace raygate::train
