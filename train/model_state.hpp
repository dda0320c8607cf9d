#pragma once
// A model (and its optimiser) to and from a Checkpoint: parameters by their state_dict
// names, RMSProp state under the same names per kind, and the checks that a checkpoint fits
// (model kind, image size, vocabulary, every name and shape) with one clear line naming the
// file when it does not.
#include <memory>
#include <string>

#include "train/checkpoint.hpp"
#include "train/model.hpp"
#include "train/recurrent_model.hpp"
#include "train/rmsprop.hpp"

namespace raygate::train {

// The tensors of `model` (and of `optimiser` when given) with the root attributes filled in
// from the model's config and the standard catalog's vocabulary. Epoch and configs are the
// caller's to set.
Checkpoint make_checkpoint(const Model& model, const RMSProp<float>* optimiser = nullptr);
Checkpoint make_checkpoint(const RecurrentModel& model, const RMSProp<float>* optimiser = nullptr);

// The ModelConfig a checkpoint was written for (from its model_config attribute).
ModelConfig model_config_of(const std::string& path, const Checkpoint& ckpt);
// The RecurrentConfig of a ga-lstm checkpoint.
RecurrentConfig recurrent_config_of(const std::string& path, const Checkpoint& ckpt);

// Copies every parameter into `model`. Throws CheckpointError naming the file when the kind,
// image size, vocabulary, a name or a shape differs, or a tensor is missing or extra.
void load_parameters(const std::string& path, const Checkpoint& ckpt, Model& model);
void load_parameters(const std::string& path, const Checkpoint& ckpt, RecurrentModel& model);
// Copies a ga checkpoint's Gated-Attention encoder (conv1-3, embedding, gru, attention: the
// tensors both networks name alike) into `model`; its other weights stay as they are. Throws
// CheckpointError naming the file for another kind, image size, vocabulary or shape.
void load_encoder(const std::string& path, const Checkpoint& ckpt, RecurrentModel& model);

// Copies the optimiser state (square_avg etc.) and its step count into `optimiser`, whose
// parameters must be `ckpt`'s. Throws CheckpointError when a kind the optimiser uses is
// missing or a shape differs.
void load_optimizer(const std::string& path, const Checkpoint& ckpt, RMSProp<float>& optimiser);

// The model of a checkpoint file, built at its own config with its weights (for predict and
// the learned policy).
std::unique_ptr<Model> load_model(const std::string& path);
std::unique_ptr<RecurrentModel> load_recurrent_model(const std::string& path);

// The vocabulary a model is built against: the standard catalog's.
const std::vector<std::string>& model_vocabulary();

}  // namespace raygate::train
