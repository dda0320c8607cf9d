#pragma once
// The Gated-Attention vectors of a GA or ga-lstm checkpoint, one per instruction (the vector depends
// only on the instruction): a heatmap like the paper's Figure 5, and linear probes telling
// which of the 64 dimensions predict the colour, type and size word an instruction names.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "eval/probe.hpp"
#include "generator/catalog.hpp"

namespace raygate::eval {

struct AttentionRow {
  int instruction_id = 0;
  std::vector<float> values;  // [64]: sigmoid outputs in [0, 1]
};

// The attention vector of every instruction of the catalog (catalog order), computed by the
// GA or ga-lstm network of the checkpoint. Throws train::CheckpointError naming the file for
// a concat checkpoint ("has no attention vectors: ... is a concat model, expected ga or ga-lstm").
std::vector<AttentionRow> attention_vectors(const std::string& checkpoint_path,
                                            const Catalog& catalog = Catalog::standard());

// The figure's row order: grouped by the object type the instruction names (torch, pillar,
// keycard, skullkey, armor, then "object" = any type), then by colour (red, green, blue,
// yellow, none), then size word, then text. Returns instruction ids.
std::vector<int> figure_order(const Catalog& catalog = Catalog::standard());

// The heatmap (BGR): one row per instruction in figure_order, one column per dimension,
// viridis colours over [0, 1], instruction text at the left, test (ZSL) instructions marked
// with "*" and an orange tab, a line between type groups, a colour bar and dimension ticks.
cv::Mat attention_heatmap(const std::vector<AttentionRow>& rows, const Catalog& catalog = Catalog::standard());

// One probe: does the instruction name `value` of `attribute`, among instructions that name
// any value of it? Fitted on the train instructions; accuracy also on the test ones.
struct AttributeProbe {
  std::string attribute;  // "colour" | "type" | "size"
  std::string value;      // "red", "torch", "tall", ...
  ProbeFit fit;           // on train instructions
  double test_accuracy = -1;  // on test instructions naming the attribute; -1 if none
  int test_samples = 0;
};

std::vector<AttributeProbe> probe_attributes(const std::vector<AttentionRow>& rows,
                                             const Catalog& catalog = Catalog::standard(),
                                             const ProbeOptions& options = {});

// The report: per probe, its top dimensions with weights, accuracies and sample counts;
// and, for each dimension, the attribute value whose probe weights it most.
nlohmann::json probes_to_json(const std::vector<AttributeProbe>& probes);
// A short human-readable summary (one line per probe).
std::string probes_to_text(const std::vector<AttributeProbe>& probes);

}  // namespace raygate::eval
