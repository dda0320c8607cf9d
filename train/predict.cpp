#include "train/predict.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "base/atomic_file.hpp"
#include "dataset/hdf5_file.hpp"
#include "train/batches.hpp"
#include "train/batch_forward.hpp"
#include "train/checkpoint.hpp"
#include "train/episode_batches.hpp"
#include "train/learned_policy.hpp"
#include "train/model_state.hpp"
#include "train/nn/threads.hpp"

namespace raygate::train {

namespace {

constexpr int kGates = GatedEncoder<float>::kGates;

// One batch through a network (train/batch_forward.hpp): its probabilities [size, 3], and
// its attention [size, 64] (null for Concat).
struct Pass {
  const float* probabilities = nullptr;
  const float* attention = nullptr;
};

Pass run(Model& model, const Batch& b, std::vector<float>&) {
  forward(model, b);
  return {model.probabilities(), model.attention()};
}

Pass run(RecurrentModel& model, const Batch& b, std::vector<float>& rows) {
  forward(model, b);
  const size_t gates = kGates;  // one gate vector per episode, shown at each of its steps
  rows.resize(static_cast<size_t>(b.size) * gates);
  size_t row = 0;
  for (size_t e = 0; e < b.lengths.size(); ++e)
    for (int t = 0; t < b.lengths[e]; ++t, ++row)
      std::copy_n(model.attention() + e * gates, gates, rows.data() + row * gates);
  return {model.probabilities(), rows.data()};
}

template <class Net>
PredictResult predict_with(const PredictOptions& o, const Checkpoint& ckpt, const TrainingData& data, Net& model,
                           BatchPlan plan) {
  const int classes = model.config().actions;
  const int gates = kGates;
  const uint64_t n = data.num_states();
  std::vector<float> scratch;

  PredictResult result;
  result.states = n;
  result.shards = data.shards().size();
  result.model_kind = ckpt.model_kind;
  const bool ga = ckpt.model_kind != model_kind_name(ModelKind::concat);
  size_t correct = 0;
  replace_file(o.out, [&](const std::string& temporary) {
    dataset::h5::File f = dataset::h5::File::create(temporary);
    f.create_float("probabilities", {n, static_cast<uint64_t>(classes)});
    if (ga) f.create_float("attention", {n, static_cast<uint64_t>(gates)});
    f.create_int32("shard", {n});
    f.create_int32("row", {n});
    f.create_int32("prediction", {n});
    f.create_int32("oracle_action", {n});
    // Reading overlaps the forward passes; HDF5 (built thread-safe) serialises the calls.
    plan.batch_size = o.batch;
    BatchStream stream(data, std::move(plan));
    Batch b;
    uint64_t first = 0;
    std::vector<int32_t> shard, row, prediction, oracle;
    while (stream.next(b)) {
      const Pass pass = run(model, b, scratch);
      shard.resize(b.size);
      row.resize(b.size);
      prediction.resize(b.size);
      oracle.resize(b.size);
      for (int i = 0; i < b.size; ++i) {
        shard[i] = static_cast<int32_t>(b.states[i].shard);
        row[i] = static_cast<int32_t>(b.states[i].row);
        prediction[i] = argmax(pass.probabilities + static_cast<size_t>(i) * classes, classes);
        oracle[i] = b.labels[i];
        correct += prediction[i] == oracle[i];
      }
      f.write_float_rows("probabilities", first, b.size, pass.probabilities);
      if (ga) f.write_float_rows("attention", first, b.size, pass.attention);
      f.write_int32_rows("shard", first, b.size, shard.data());
      f.write_int32_rows("row", first, b.size, row.data());
      f.write_int32_rows("prediction", first, b.size, prediction.data());
      f.write_int32_rows("oracle_action", first, b.size, oracle.data());
      first += b.size;
      if (o.progress && isatty(2))
        std::fprintf(stderr, "\r\033[Kpredict: %llu/%llu states", static_cast<unsigned long long>(first),
                     static_cast<unsigned long long>(n));
    }
    nlohmann::json shards = nlohmann::json::array();
    for (const auto& s : data.shards()) shards.push_back(s.path());
    f.write_string_attr(f.id(), "shards", shards.dump());
    f.write_string_attr(f.id(), "checkpoint", o.checkpoint);
    f.write_string_attr(f.id(), "model_kind", ckpt.model_kind);
    f.write_int_attr(f.id(), "checkpoint_epoch", ckpt.epoch);
    f.write_int_attr(f.id(), "states", static_cast<int64_t>(n));
    f.write_string_attr(f.id(), "tool_version", RAYGATE_VERSION);
    f.close();
  });
  result.accuracy = n ? static_cast<double>(correct) / static_cast<double>(n) : 0;
  if (o.progress)
    std::fprintf(stderr, "%spredict: %zu states from %zu shards, action accuracy %.4f -> %s\n", isatty(2) ? "\r\033[K" : "",
                 result.states, result.shards, result.accuracy, o.out.c_str());
  return result;
}

}  // namespace

PredictResult predict(const PredictOptions& o) {
  if (o.checkpoint.empty()) throw std::invalid_argument("no checkpoint given (--checkpoint)");
  if (o.out.empty()) throw std::invalid_argument("no output file given (--out)");
  if (o.batch < 1) throw std::invalid_argument("--batch must be at least 1");
  if (o.threads < 0) throw std::invalid_argument("--threads must be at least 0 (0: every core)");
  nn::set_threads(nn::threads_for(o.threads));

  const Checkpoint ckpt = load_checkpoint(o.checkpoint);
  TrainingData data(o.data);
  require_image_size(o.checkpoint, ckpt, data.height(), data.width());
  if (ckpt.model_kind == model_kind_name(ModelKind::ga_lstm)) {
    // Episode by episode from each one's first step, so that the network has its memory.
    RecurrentModel model(recurrent_config_of(o.checkpoint, ckpt));
    load_parameters(o.checkpoint, ckpt, model);
    return predict_with(o, ckpt, data, model, episode_plan(episodes_of(data, data.all_states()), o.batch, false, false, 0, 0));
  }
  Model model(model_config_of(o.checkpoint, ckpt));
  load_parameters(o.checkpoint, ckpt, model);
  BatchPlan plan;
  plan.states = data.all_states();
  return predict_with(o, ckpt, data, model, std::move(plan));
}

}  // namespace raygate::train
