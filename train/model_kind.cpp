#include "train/model_kind.hpp"

#include <stdexcept>

#include "base/error_text.hpp"

namespace raygate::train {

ModelKind parse_model_kind(const std::string& name) {
  if (name == "ga" || name == "gated-attention" || name == "gated_attention") return ModelKind::gated_attention;
  if (name == "concat") return ModelKind::concat;
  if (name == "ga-lstm") return ModelKind::ga_lstm;
  throw std::runtime_error("unknown model " + quoted(name) + " (expected ga, concat or ga-lstm)");
}

std::string model_kind_name(ModelKind kind) {
  switch (kind) {
    case ModelKind::gated_attention: return "ga";
    case ModelKind::concat: return "concat";
    case ModelKind::ga_lstm: return "ga-lstm";
  }
  return "?";
}

double paper_parameter_count(ModelKind kind) {
  switch (kind) {
    case ModelKind::gated_attention: return 5.09e6;
    case ModelKind::concat: return 5.21e6;
    case ModelKind::ga_lstm: return 0;
  }
  return 0;
}

}  // namespace raygate::train
