#pragma once
// Which network: the paper's feed-forward imitation networks (Concat, Gated-Attention; one
// frame per decision, train/model.hpp) or its recurrent Gated-Attention network after
// A3C_LSTM_GA (memory over an episode, train/recurrent_model.hpp).
#include <string>

namespace raygate::train {

enum class ModelKind { concat, gated_attention, ga_lstm };

// "ga" | "concat" | "ga-lstm" (also "gated-attention"); throws for anything else.
ModelKind parse_model_kind(const std::string& name);
std::string model_kind_name(ModelKind kind);  // "ga" | "concat" | "ga-lstm"
// Whether the network carries memory from step to step (trained on whole episodes).
inline bool is_recurrent(ModelKind kind) { return kind == ModelKind::ga_lstm; }
// The paper's reported parameter count (BC/DAgger): Concat 5.21M, GA 5.09M; 0 for ga-lstm
// (the paper reports none for its A3C network).
double paper_parameter_count(ModelKind kind);

}  // namespace raygate::train
