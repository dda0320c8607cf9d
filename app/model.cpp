// `raygate model`: the network's layers with output shapes, every parameter tensor with its
// PyTorch name, shape and count, and the total beside the paper's figure.
#include <cstdio>
#include <memory>

#include "app/command.hpp"
#include "generator/catalog.hpp"
#include "train/model.hpp"

namespace raygate::app {
namespace {

std::string shape_text(const std::vector<int>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

void add_model(CLI::App& root) {
  auto* cmd = root.add_subcommand("model", "Print a network's layers, output shapes and parameter counts (vs the paper)");
  auto model = std::make_shared<std::string>("ga");
  auto config = std::make_shared<train::ModelConfig>();
  cmd->add_option("--model", *model, "Network: ga (Gated-Attention) or concat")->capture_default_str()->check(CLI::IsMember({"ga", "concat"}));
  cmd->add_option("--height", config->height, "Input frame height")->capture_default_str()->check(CLI::Range(44, 4096));
  cmd->add_option("--width", config->width, "Input frame width")->capture_default_str()->check(CLI::Range(44, 4096));
  cmd->add_option("--embedding", config->embedding, "Word embedding size (the original code's 32)")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->callback([model, config] {
    train::ModelConfig c = *config;
    c.kind = train::parse_model_kind(*model);
    c.vocabulary = static_cast<int>(Catalog::standard().vocabulary().size());
    const train::Model net(c, 1);
    std::printf("%s network, input 3x%dx%d, vocabulary %d\n\n", *model == "ga" ? "Gated-Attention" : "Concat", c.height,
                c.width, c.vocabulary);
    std::printf("%-28s %-12s %s\n", "layer", "output", "parameters");
    for (const auto& row : net.summary()) {
      std::string params;
      for (const auto& p : row.parameters) params += (params.empty() ? "" : ", ") + p;
      std::printf("%-28s %-12s %s\n", row.layer.c_str(), row.output.c_str(), params.c_str());
    }
    std::printf("\n%-20s %-20s %12s\n", "tensor", "shape", "count");
    for (const auto* p : net.parameters())
      std::printf("%-20s %-20s %12zu\n", p->name.c_str(), shape_text(p->shape).c_str(), p->size());
    const double paper = train::paper_parameter_count(c.kind);
    std::printf("%-41s %12zu  (%.2fM; the paper: %.2fM, %+.3fM)\n", "total", net.parameter_count(),
                net.parameter_count() / 1e6, paper / 1e6, (net.parameter_count() - paper) / 1e6);
  });
}

}  // namespace
RAYGATE_COMMAND("model", add_model);
}  // namespace raygate::app
