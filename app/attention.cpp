// raygate attention: the GA attention vector of every instruction as a heatmap (the paper's
// Figure 5), and the Ceres probes saying which dimensions predict colour, type and size.
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "app/command.hpp"
#include "base/atomic_file.hpp"
#include "eval/attention.hpp"
#include "eval/image_file.hpp"

namespace raygate::app {
namespace {

struct AttentionFlags {
  std::string checkpoint, out, json_out;
  double l2 = 1e-2;
  int top = 5;
};

void add_attention(CLI::App& root) {
  auto f = std::make_shared<AttentionFlags>();
  auto* cmd = root.add_subcommand(
      "attention",
      "Gated-Attention analysis of a GA or ga-lstm checkpoint: the 64-d attention vector of each of the 70 instructions (it "
      "depends only on the instruction) as a heatmap PNG, rows grouped by object type and colour, zero-shot test "
      "instructions marked; and L2-regularised logistic probes (fitted with Ceres on the train instructions) "
      "naming the dimensions that best predict each colour, type and size word, printed and written as JSON");
  cmd->add_option("--checkpoint", f->checkpoint, "GA or ga-lstm checkpoint (.h5)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", f->out, "Heatmap PNG to write")->required();
  cmd->add_option("--json", f->json_out, "Probe report JSON (default: beside the PNG, <out>.json)");
  cmd->add_option("--l2", f->l2, "Probe L2 strength (on centred attention values)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--top", f->top, "Dimensions reported per probe")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->callback([f] {
    namespace fs = std::filesystem;
    const std::vector<eval::AttentionRow> rows = eval::attention_vectors(f->checkpoint);
    const cv::Mat heatmap = eval::attention_heatmap(rows);
    eval::write_image(f->out, heatmap);

    eval::ProbeOptions po;
    po.l2 = f->l2;
    po.top = f->top;
    const std::vector<eval::AttributeProbe> probes = eval::probe_attributes(rows, Catalog::standard(), po);
    nlohmann::json vectors = nlohmann::json::array();
    for (const eval::AttentionRow& r : rows) {
      const Instruction& in = Catalog::standard().instruction(r.instruction_id);
      vectors.push_back({{"instruction", in.text}, {"split", to_string(in.split)}, {"attention", r.values}});
    }
    const nlohmann::json report = {{"checkpoint", f->checkpoint},
                                   {"heatmap", f->out},
                                   {"probe", {{"model", "one-vs-rest logistic regression, L2 " + std::to_string(f->l2) +
                                                            ", Ceres GradientProblemSolver (L-BFGS), fitted on the "
                                                            "train instructions naming the attribute"}}},
                                   {"probes", eval::probes_to_json(probes)},
                                   {"vectors", vectors}};
    const std::string json_path = f->json_out.empty() ? fs::path(f->out).replace_extension(".json").string() : f->json_out;
    write_file_atomically(json_path, report.dump(2) + "\n");
    std::printf("%s", eval::probes_to_text(probes).c_str());
    std::printf("wrote %s (%d x %d) and %s\n", f->out.c_str(), heatmap.cols, heatmap.rows, json_path.c_str());
  });
}

}  // namespace

RAYGATE_COMMAND("attention", add_attention);

}  // namespace raygate::app
