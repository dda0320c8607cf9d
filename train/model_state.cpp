#include "train/model_state.hpp"

#include <nlohmann/json.hpp>

#include "generator/catalog.hpp"

namespace raygate::train {
namespace {

std::string shape_text(const std::vector<uint64_t>& s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? "," : "") + std::to_string(s[i]);
  return out + "]";
}

std::vector<uint64_t> shape_of(const nn::Parameter<float>& p) { return {p.shape.begin(), p.shape.end()}; }

NamedTensor tensor_of(const std::string& name, const std::vector<uint64_t>& shape, const std::vector<float>& values) {
  return NamedTensor{name, shape, values};
}

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw CheckpointError(path + ": " + what); }

template <class Net>
Checkpoint checkpoint_of(const Net& model, const std::string& kind, const RMSProp<float>* optimiser) {
  Checkpoint c;
  c.model_kind = kind;
  c.vocabulary = model_vocabulary();
  c.height = model.config().height;
  c.width = model.config().width;
  c.model_config_json = model.config().to_json();
  c.tool_version = RAYGATE_VERSION;
  for (const nn::Parameter<float>* p : model.parameters()) c.parameters.push_back(tensor_of(p->name, shape_of(*p), p->value));
  if (optimiser) {
    const RMSProp<float>& opt = *optimiser;
    const auto& params = opt.parameters();
    for (const std::string& k : opt.state_kinds())
      for (size_t i = 0; i < params.size(); ++i)
        c.optimizer[k].push_back(tensor_of(params[i]->name, shape_of(*params[i]), opt.state(k, i)));
    nlohmann::json j = nlohmann::json::parse(opt.options().to_json());
    j["step"] = opt.steps();
    c.optimizer_json = j.dump();
  }
  return c;
}

// The frames and words `model` is built for are `ckpt`'s.
template <class Net>
void require_same_frames(const std::string& path, const Checkpoint& ckpt, const Net& model) {
  if (ckpt.height != model.config().height || ckpt.width != model.config().width)
    fail(path, "checkpoint image size " + std::to_string(ckpt.height) + "x" + std::to_string(ckpt.width) +
                   ", model is " + std::to_string(model.config().height) + "x" + std::to_string(model.config().width));
  if (ckpt.vocabulary != model_vocabulary())
    fail(path, "checkpoint vocabulary (" + std::to_string(ckpt.vocabulary.size()) +
                   " words) differs from this raygate's (" + std::to_string(model_vocabulary().size()) + ")");
}

// Every parameter of `model` from `ckpt`, after checking kind, image size, vocabulary and
// every name and shape.
template <class Net>
void copy_parameters(const std::string& path, const Checkpoint& ckpt, const std::string& kind, Net& model) {
  require_model_kind(path, ckpt, kind);
  require_same_frames(path, ckpt, model);
  const auto params = model.parameters();
  for (nn::Parameter<float>* p : params) {
    const NamedTensor* t = ckpt.find(p->name);
    if (!t) fail(path, "missing tensor " + p->name);
    if (t->shape != shape_of(*p))
      fail(path, "tensor " + p->name + " has shape " + shape_text(t->shape) + ", expected " + shape_text(shape_of(*p)));
  }
  for (const NamedTensor& t : ckpt.parameters) {
    bool known = false;
    for (const nn::Parameter<float>* p : params) known = known || p->name == t.name;
    if (!known) fail(path, "unexpected tensor " + t.name + " for a " + ckpt.model_kind + " model");
  }
  for (nn::Parameter<float>* p : params) p->value = ckpt.find(p->name)->values;
}

// The model_config attribute's sizes, when a checkpoint has them (sizes other than the paper's).
void take_sizes(const nlohmann::json& j, std::initializer_list<std::pair<const char*, int*>> fields) {
  if (!j.is_object()) return;
  for (const auto& [key, field] : fields)
    if (j.contains(key) && j[key].is_number_integer()) *field = j[key].get<int>();
}

}  // namespace

const std::vector<std::string>& model_vocabulary() { return Catalog::standard().vocabulary(); }

Checkpoint make_checkpoint(const Model& model, const RMSProp<float>* optimiser) {
  return checkpoint_of(model, model_kind_name(model.kind()), optimiser);
}

Checkpoint make_checkpoint(const RecurrentModel& model, const RMSProp<float>* optimiser) {
  return checkpoint_of(model, model_kind_name(ModelKind::ga_lstm), optimiser);
}

ModelConfig model_config_of(const std::string& path, const Checkpoint& ckpt) {
  ModelConfig m;
  try {
    m.kind = parse_model_kind(ckpt.model_kind);
  } catch (const std::exception&) {
    fail(path, "unknown model kind '" + ckpt.model_kind + "'");
  }
  m.height = ckpt.height;
  m.width = ckpt.width;
  m.vocabulary = static_cast<int>(ckpt.vocabulary.size());
  nlohmann::json j = nlohmann::json::parse(ckpt.model_config_json, nullptr, false);
  take_sizes(j, {{"embedding", &m.embedding}, {"hidden", &m.hidden}, {"fc", &m.fc}, {"actions", &m.actions}});
  if (j.is_object()) {
    // A network with the previous-action input, a setting since removed (no measured gain).
    if (j.value("previous_action", false) == true)
      fail(path, "a network with the previous-action input, which this raygate no longer has "
                 "(docs/notes/2026-12-20-removed-settings.md)");
  }
  try {
    m.validate();
  } catch (const std::exception& e) {
    fail(path, e.what());
  }
  return m;
}

void load_parameters(const std::string& path, const Checkpoint& ckpt, Model& model) {
  copy_parameters(path, ckpt, model_kind_name(model.kind()), model);
}

void load_parameters(const std::string& path, const Checkpoint& ckpt, RecurrentModel& model) {
  copy_parameters(path, ckpt, model_kind_name(ModelKind::ga_lstm), model);
}

void load_encoder(const std::string& path, const Checkpoint& ckpt, RecurrentModel& model) {
  require_model_kind(path, ckpt, model_kind_name(ModelKind::gated_attention));
  require_same_frames(path, ckpt, model);
  int copied = 0;
  for (nn::Parameter<float>* p : model.parameters()) {
    const NamedTensor* t = ckpt.find(p->name);
    if (!t) continue;  // the recurrent head: linear, lstm, time_emb_layer, actor_linear
    if (t->shape != shape_of(*p))
      fail(path, "tensor " + p->name + " has shape " + shape_text(t->shape) + ", the recurrent network's is " +
                     shape_text(shape_of(*p)));
    p->value = t->values;
    ++copied;
  }
  if (copied == 0) fail(path, "no encoder tensor (conv1.weight ...) to copy");
}

RecurrentConfig recurrent_config_of(const std::string& path, const Checkpoint& ckpt) {
  require_model_kind(path, ckpt, model_kind_name(ModelKind::ga_lstm));
  RecurrentConfig r;
  r.height = ckpt.height;
  r.width = ckpt.width;
  r.vocabulary = static_cast<int>(ckpt.vocabulary.size());
  take_sizes(nlohmann::json::parse(ckpt.model_config_json, nullptr, false),
             {{"embedding", &r.embedding}, {"hidden", &r.hidden}, {"linear", &r.linear}, {"lstm", &r.lstm},
              {"time_embedding", &r.time_embedding}, {"max_steps", &r.max_steps}, {"actions", &r.actions}});
  try {
    r.validate();
  } catch (const std::exception& e) {
    fail(path, e.what());
  }
  return r;
}

void load_optimizer(const std::string& path, const Checkpoint& ckpt, RMSProp<float>& optimiser) {
  const auto& params = optimiser.parameters();
  for (const std::string& kind : optimiser.state_kinds()) {
    auto it = ckpt.optimizer.find(kind);
    if (it == ckpt.optimizer.end()) fail(path, "missing optimizer state /optimizer/" + kind);
    for (size_t i = 0; i < params.size(); ++i) {
      const NamedTensor* t = nullptr;
      for (const NamedTensor& x : it->second)
        if (x.name == params[i]->name) t = &x;
      if (!t) fail(path, "missing optimizer state /optimizer/" + kind + "/" + params[i]->name);
      if (t->shape != shape_of(*params[i]))
        fail(path, "optimizer state /optimizer/" + kind + "/" + params[i]->name + " has shape " +
                       shape_text(t->shape) + ", expected " + shape_text(shape_of(*params[i])));
      optimiser.state(kind, i) = t->values;
    }
  }
  const nlohmann::json j = nlohmann::json::parse(ckpt.optimizer_json, nullptr, false);
  if (!j.is_object() || !j.contains("step") || !j["step"].is_number_integer())
    fail(path, "optimizer state has no step count");
  optimiser.set_steps(j["step"].get<int64_t>());
}

std::unique_ptr<Model> load_model(const std::string& path) {
  const Checkpoint ckpt = load_checkpoint(path);
  auto model = std::make_unique<Model>(model_config_of(path, ckpt));
  load_parameters(path, ckpt, *model);
  return model;
}

std::unique_ptr<RecurrentModel> load_recurrent_model(const std::string& path) {
  const Checkpoint ckpt = load_checkpoint(path);
  auto model = std::make_unique<RecurrentModel>(recurrent_config_of(path, ckpt));
  load_parameters(path, ckpt, *model);
  return model;
}

}  // namespace raygate::train
