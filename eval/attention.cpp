// Attention heatmap and attribute probes. The vectors themselves come from the GA network
// (attention_vectors, at the end of this file).
#include "eval/attention.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <cstdio>
#include <map>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include <opencv2/imgproc.hpp>

#include "train/checkpoint.hpp"
#include "train/gated_encoder.hpp"
#include "train/model_state.hpp"

namespace raygate::eval {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
const cv::Scalar kInk{40, 40, 40};
const cv::Scalar kTestMark{0, 140, 255};  // orange (BGR)

int type_rank(const Description& d) { return d.type ? static_cast<int>(*d.type) : 5; }
int colour_rank(const Description& d) { return d.colour ? static_cast<int>(*d.colour) : 4; }
std::string type_name(const Description& d) { return d.type ? to_string(*d.type) : "object"; }

const char* size_name(SizeWord s) { return s == SizeWord::Short ? "short" : s == SizeWord::Tall ? "tall" : "none"; }

cv::Mat viridis_row(const std::vector<float>& v) {
  cv::Mat grey(1, static_cast<int>(v.size()), CV_8UC1);
  for (size_t i = 0; i < v.size(); ++i)
    grey.at<uint8_t>(0, static_cast<int>(i)) =
        static_cast<uint8_t>(std::clamp(v[i], 0.0f, 1.0f) * 255.0f + 0.5f);
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_VIRIDIS);
  return colour;
}

}  // namespace

std::vector<int> figure_order(const Catalog& catalog) {
  std::vector<int> ids;
  for (const Instruction& in : catalog.instructions()) ids.push_back(in.id);
  std::stable_sort(ids.begin(), ids.end(), [&](int a, int b) {
    const Instruction& x = catalog.instruction(a);
    const Instruction& y = catalog.instruction(b);
    auto key = [](const Instruction& i) {
      const Description& d = i.description;
      return std::make_tuple(type_rank(d), colour_rank(d), d.size_word ? static_cast<int>(*d.size_word) : 0,
                             static_cast<int>(d.superlative), i.object_phrase);
    };
    return key(x) < key(y);
  });
  return ids;
}

cv::Mat attention_heatmap(const std::vector<AttentionRow>& rows, const Catalog& catalog) {
  if (rows.empty()) throw std::invalid_argument("attention heatmap: no rows");
  const int dims = static_cast<int>(rows.front().values.size());
  std::map<int, const AttentionRow*> by_id;
  for (const AttentionRow& r : rows) {
    if (static_cast<int>(r.values.size()) != dims)
      throw std::invalid_argument("attention heatmap: rows of different lengths");
    by_id[r.instruction_id] = &r;
  }
  std::vector<int> order;
  for (int id : figure_order(catalog))
    if (by_id.count(id)) order.push_back(id);

  const int cell_w = 10, cell_h = 14;
  const double text_scale = 0.42;
  int label_w = 0, group_w = 0;
  for (int id : order) {
    int base = 0;
    label_w = std::max(label_w, cv::getTextSize(catalog.instruction(id).object_phrase + " *", kFont, text_scale, 1, &base).width);
    group_w = std::max(group_w, cv::getTextSize(type_name(catalog.instruction(id).description), kFont, 0.45, 1, &base).width);
  }
  const int margin = 10, tab_w = 6;
  const int x_group = margin, x_label = x_group + group_w + 14, x_tab = x_label + label_w + 6;
  const int x_map = x_tab + tab_w + 4, top = 58;
  const int map_w = dims * cell_w, map_h = static_cast<int>(order.size()) * cell_h;
  const int bar_h = 14, bottom = 70;
  const int width = x_map + map_w + margin, height = top + map_h + bottom;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));

  cv::putText(img, "Gated-Attention vector per instruction (" + std::to_string(dims) + " dims)", {margin, 20},
              kFont, 0.55, kInk, 1, cv::LINE_AA);
  cv::putText(img, "* and orange tab: test (zero-shot) instruction", {margin, 38}, kFont, 0.42, kInk, 1, cv::LINE_AA);
  for (int d = 0; d < dims; d += 8) {  // dimension ticks
    int x = x_map + d * cell_w + cell_w / 2;
    cv::line(img, {x, top - 4}, {x, top - 1}, kInk, 1);
    cv::putText(img, std::to_string(d), {x - 4, top - 7}, kFont, 0.35, kInk, 1, cv::LINE_AA);
  }

  std::string last_group;
  for (size_t k = 0; k < order.size(); ++k) {
    const Instruction& in = catalog.instruction(order[k]);
    const int y = top + static_cast<int>(k) * cell_h;
    std::string group = type_name(in.description);
    if (group != last_group) {
      if (k > 0) cv::line(img, {x_group, y}, {x_map + map_w, y}, kInk, 1);
      cv::putText(img, group, {x_group, y + cell_h - 3}, kFont, 0.45, kInk, 1, cv::LINE_AA);
      last_group = group;
    }
    const bool test = in.split == Split::Test;
    cv::putText(img, in.object_phrase + (test ? " *" : ""), {x_label, y + cell_h - 3}, kFont, text_scale,
                test ? kTestMark : kInk, 1, cv::LINE_AA);
    if (test) cv::rectangle(img, cv::Rect(x_tab, y + 1, tab_w, cell_h - 2), kTestMark, cv::FILLED);
    cv::Mat colours = viridis_row(by_id[order[k]]->values);
    cv::Mat cells;
    cv::resize(colours, cells, {map_w, cell_h - 1}, 0, 0, cv::INTER_NEAREST);
    cells.copyTo(img(cv::Rect(x_map, y, map_w, cell_h - 1)));
  }
  cv::rectangle(img, cv::Rect(x_map - 1, top - 1, map_w + 2, map_h + 1), kInk, 1);

  // Colour bar 0..1 under the map.
  const int bar_y = top + map_h + 18;
  std::vector<float> ramp(256);
  for (int i = 0; i < 256; ++i) ramp[i] = i / 255.0f;
  cv::Mat bar;
  cv::resize(viridis_row(ramp), bar, {map_w / 2, bar_h}, 0, 0, cv::INTER_LINEAR);
  bar.copyTo(img(cv::Rect(x_map, bar_y, bar.cols, bar.rows)));
  cv::rectangle(img, cv::Rect(x_map - 1, bar_y - 1, bar.cols + 2, bar.rows + 2), kInk, 1);
  for (auto [v, s] : {std::pair{0.0, "0"}, {0.5, "0.5"}, {1.0, "1"}})
    cv::putText(img, s, {x_map + static_cast<int>(v * (bar.cols - 1)) - 4, bar_y + bar_h + 16}, kFont, 0.4, kInk,
                1, cv::LINE_AA);
  cv::putText(img, "attention (sigmoid)", {x_map + bar.cols + 12, bar_y + bar_h - 2}, kFont, 0.42, kInk, 1,
              cv::LINE_AA);
  return img;
}

std::vector<AttributeProbe> probe_attributes(const std::vector<AttentionRow>& rows, const Catalog& catalog,
                                             const ProbeOptions& options) {
  struct Attribute {
    std::string name;
    std::vector<std::string> values;
    std::function<std::optional<std::string>(const Description&)> of;
  };
  const std::vector<Attribute> attributes = {
      {"colour", {"red", "green", "blue", "yellow"},
       [](const Description& d) { return d.colour ? std::optional<std::string>(to_string(*d.colour)) : std::nullopt; }},
      {"type", {"torch", "pillar", "keycard", "skullkey", "armor"},
       [](const Description& d) { return d.type ? std::optional<std::string>(to_string(*d.type)) : std::nullopt; }},
      {"size", {"short", "tall"},
       [](const Description& d) {
         return d.size_word && *d.size_word != SizeWord::None ? std::optional<std::string>(size_name(*d.size_word))
                                                              : std::nullopt;
       }},
  };
  std::vector<AttributeProbe> probes;
  for (const Attribute& a : attributes)
    for (const std::string& value : a.values) {
      std::vector<std::vector<double>> x_train, x_test;
      std::vector<int> y_train, y_test;
      for (const AttentionRow& r : rows) {
        const Instruction& in = catalog.instruction(r.instruction_id);
        auto v = a.of(in.description);
        if (!v) continue;
        std::vector<double> x(r.values.begin(), r.values.end());
        (in.split == Split::Train ? x_train : x_test).push_back(std::move(x));
        (in.split == Split::Train ? y_train : y_test).push_back(*v == value);
      }
      const int pos = static_cast<int>(std::count(y_train.begin(), y_train.end(), 1));
      if (x_train.empty() || pos == 0 || pos == static_cast<int>(y_train.size())) continue;  // nothing to separate
      AttributeProbe p;
      p.attribute = a.name;
      p.value = value;
      p.fit = fit_probe(x_train, y_train, options);
      if (!x_test.empty()) {
        int right = 0;
        for (size_t i = 0; i < x_test.size(); ++i) right += (p.fit.probability(x_test[i]) > 0.5) == (y_test[i] == 1);
        p.test_samples = static_cast<int>(x_test.size());
        p.test_accuracy = static_cast<double>(right) / x_test.size();
      }
      probes.push_back(std::move(p));
    }
  return probes;
}

nlohmann::json probes_to_json(const std::vector<AttributeProbe>& probes) {
  nlohmann::json out = nlohmann::json::array();
  for (const AttributeProbe& p : probes) {
    nlohmann::json top = nlohmann::json::array();
    for (int d : p.fit.top_dims) top.push_back({{"dim", d}, {"weight", p.fit.weights[d]}});
    nlohmann::json j = {{"attribute", p.attribute},
                        {"value", p.value},
                        {"top_dims", top},
                        {"train_accuracy", p.fit.train_accuracy},
                        {"train_samples", p.fit.samples},
                        {"train_positives", p.fit.positives},
                        {"loss", p.fit.loss},
                        {"converged", p.fit.converged},
                        {"weights", p.fit.weights},
                        {"bias", p.fit.bias}};
    if (p.test_samples > 0) {
      j["test_accuracy"] = p.test_accuracy;
      j["test_samples"] = p.test_samples;
    }
    out.push_back(std::move(j));
  }
  return out;
}

std::string probes_to_text(const std::vector<AttributeProbe>& probes) {
  std::ostringstream s;
  char buf[64];
  for (const AttributeProbe& p : probes) {
    s << p.attribute << "=" << p.value << ": top dims";
    for (int d : p.fit.top_dims) {
      std::snprintf(buf, sizeof buf, " %d(%+.2f)", d, p.fit.weights[d]);
      s << buf;
    }
    std::snprintf(buf, sizeof buf, "; train acc %.2f (%d/%d positive)", p.fit.train_accuracy, p.fit.positives,
                  p.fit.samples);
    s << buf;
    if (p.test_samples > 0) {
      std::snprintf(buf, sizeof buf, ", test-instruction acc %.2f (n=%d)", p.test_accuracy, p.test_samples);
      s << buf;
    }
    s << "\n";
  }
  return s.str();
}

namespace {

// The gates of a chunk of instructions: one sample (GA) or one one-step episode (ga-lstm) each.
const float* gates_of(train::Model& model, const float* frames, const std::vector<std::vector<int>>& tokens) {
  model.forward(frames, tokens, train::FrameLayout::hwc);
  return model.attention();
}

const float* gates_of(train::RecurrentModel& model, const float* frames, const std::vector<std::vector<int>>& tokens) {
  model.forward(frames, tokens, std::vector<int>(tokens.size(), 1), train::FrameLayout::hwc);
  return model.attention();
}

template <class Net>
std::vector<AttentionRow> gates_by_instruction(Net& model, const Catalog& catalog) {
  const int h = model.config().height, w = model.config().width;
  // The gates depend only on the instruction: any frame will do, so feed black ones, a few
  // instructions at a time to bound the activations' memory.
  constexpr int kChunk = 8;
  constexpr int kDims = train::GatedEncoder<float>::kGates;
  std::vector<float> frames(static_cast<size_t>(kChunk) * h * w * 3, 0.0f);
  std::vector<AttentionRow> rows;
  const auto& all = catalog.instructions();
  for (size_t first = 0; first < all.size(); first += kChunk) {
    std::vector<std::vector<int>> tokens;
    for (size_t i = first; i < std::min(all.size(), first + kChunk); ++i) tokens.push_back(all[i].tokens);
    const float* a = gates_of(model, frames.data(), tokens);
    if (!a) throw std::logic_error("attention: the network has no gates");
    for (size_t k = 0; k < tokens.size(); ++k) {
      rows.push_back({all[first + k].id, std::vector<float>(a + k * kDims, a + (k + 1) * kDims)});
    }
  }
  return rows;
}

}  // namespace

std::vector<AttentionRow> attention_vectors(const std::string& checkpoint_path, const Catalog& catalog) {
  const train::Checkpoint header = train::load_checkpoint_header(checkpoint_path);
  if (header.model_kind == "ga-lstm") return gates_by_instruction(*train::load_recurrent_model(checkpoint_path), catalog);
  if (header.model_kind != "ga")
    throw train::CheckpointError(checkpoint_path + ": has no attention vectors: the checkpoint is a " +
                                 header.model_kind + " model, expected ga or ga-lstm (Gated-Attention)");
  return gates_by_instruction(*train::load_model(checkpoint_path), catalog);
}

}  // namespace raygate::eval
