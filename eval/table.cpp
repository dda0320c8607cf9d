// The accuracy table: paper numbers, cell records, the preset format, and the writers
// (Markdown in the paper's layout, CSV, JSON, learning-curve PNG).
#include "eval/table.hpp"

#include <unistd.h>

#include <functional>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "dataset/atomic_file.hpp"
#include "dataset/error_text.hpp"
#include "eval/plot.hpp"

namespace raygate::eval {
namespace fs = std::filesystem;
using nlohmann::json;

// ---------------------------------------------------------------------------------------
// The paper's Table 1 (imitation learning), MT / ZSL (docs/world.md, "The task's facts").

std::optional<PaperCell> paper_number(const std::string& algo, const std::string& model,
                                      const std::string& mode) {
  static const std::map<std::string, std::map<std::string, PaperCell>> table = {
      {"bc concat", {{"easy", {0.86, 0.71}}, {"medium", {0.23, 0.15}}, {"hard", {0.20, 0.15}}}},
      {"bc ga", {{"easy", {0.97, 0.81}}, {"medium", {0.30, 0.23}}, {"hard", {0.36, 0.29}}}},
      {"dagger concat", {{"easy", {0.92, 0.73}}, {"medium", {0.45, 0.23}}, {"hard", {0.19, 0.13}}}},
      {"dagger ga", {{"easy", {0.94, 0.85}}, {"medium", {0.55, 0.40}}, {"hard", {0.29, 0.30}}}},
  };
  auto row = table.find(algo + " " + model);
  if (row == table.end()) return std::nullopt;
  auto cell = row->second.find(mode);
  if (cell == row->second.end()) return std::nullopt;
  return cell->second;
}

std::string row_name(const std::string& algo, const std::string& model) {
  std::string a = algo == "bc" ? "BC" : algo == "dagger" ? "DAgger" : algo;
  std::string m = model == "ga" ? "GA" : model == "concat" ? "Concat" : model;
  return a + " " + m;
}

std::string oracle_line(const OracleRow& row) {
  return "oracle (" + row.variant + ") " + row.mode + ": MT " + std::to_string(row.mt.accuracy).substr(0, 5) +
         ", ZSL " + std::to_string(row.zsl.accuracy).substr(0, 5);
}

// ---------------------------------------------------------------------------------------
// Records.

json to_json(const Score& s) {
  return {{"episodes", s.episodes}, {"successes", s.successes}, {"accuracy", s.accuracy},
          {"ci_low", s.low}, {"ci_high", s.high}};
}

Score score_from_json(const json& j) {
  Score s;
  s.episodes = j.at("episodes").get<int>();
  s.successes = j.at("successes").get<int>();
  s.accuracy = j.at("accuracy").get<double>();
  s.low = j.at("ci_low").get<double>();
  s.high = j.at("ci_high").get<double>();
  return s;
}

json to_json(const CellResult& c) {
  json j = {{"algo", c.algo}, {"model", c.model}, {"mode", c.mode}, {"mt", to_json(c.mt)},
            {"zsl", to_json(c.zsl)}, {"curve", c.curve}, {"wall_seconds", c.wall_seconds},
            {"run_dir", c.run_dir}};
  if (c.greedy_mt.episodes > 0) j["greedy_mt"] = to_json(c.greedy_mt);
  if (c.greedy_zsl.episodes > 0) j["greedy_zsl"] = to_json(c.greedy_zsl);
  if (auto p = paper_number(c.algo, c.model, c.mode)) j["paper"] = {{"mt", p->mt}, {"zsl", p->zsl}};
  if (!c.gemm.empty()) j["ran"] = {{"gemm", c.gemm}, {"threads", c.threads}, {"finished", c.finished}};
  return j;
}

CellResult cell_from_json(const json& j) {
  CellResult c;
  c.algo = j.at("algo").get<std::string>();
  c.model = j.at("model").get<std::string>();
  c.mode = j.at("mode").get<std::string>();
  c.mt = score_from_json(j.at("mt"));
  c.zsl = score_from_json(j.at("zsl"));
  c.curve = j.at("curve").get<std::vector<double>>();
  c.wall_seconds = j.value("wall_seconds", 0.0);
  c.run_dir = j.value("run_dir", std::string());
  if (j.contains("greedy_mt")) c.greedy_mt = score_from_json(j.at("greedy_mt"));
  if (j.contains("greedy_zsl")) c.greedy_zsl = score_from_json(j.at("greedy_zsl"));
  if (j.contains("ran")) {
    const json& ran = j.at("ran");
    c.gemm = ran.value("gemm", std::string());
    c.threads = ran.value("threads", 0);
    c.finished = ran.value("finished", std::string());
  }
  return c;
}

// ---------------------------------------------------------------------------------------
// Writers.

namespace {

std::string fixed(double v, int decimals = 2) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string with_interval(const Score& s) {
  if (s.episodes == 0) return "n/a";
  return fixed(s.accuracy) + " [" + fixed(s.low) + ", " + fixed(s.high) + "]";
}

const CellResult* find_cell(const TableResult& t, const std::string& algo, const std::string& model,
                            const std::string& mode) {
  for (const CellResult& c : t.cells)
    if (c.algo == algo && c.model == model && c.mode == mode) return &c;
  return nullptr;
}

const OracleRow* find_oracle(const TableResult& t, const std::string& mode) {
  const OracleRow* found = nullptr;
  for (const OracleRow& r : t.oracle)
    if (r.mode == mode) found = &r;  // the last, as before
  return found;
}

// Rows in the paper's order, limited to the algorithms and models present.
std::vector<std::pair<std::string, std::string>> rows_of(const TableResult& t) {
  std::vector<std::pair<std::string, std::string>> rows;
  for (const char* algo : {"bc", "dagger"})
    for (const char* model : {"concat", "ga"})
      for (const CellResult& c : t.cells)
        if (c.algo == algo && c.model == model) {
          rows.emplace_back(algo, model);
          break;
        }
  return rows;
}

}  // namespace

std::string to_markdown(const TableResult& t) {
  std::ostringstream md;
  md << "# Accuracy: " << t.name << "\n\n";
  md << "Share of episodes reaching the correct object within T = 30 steps, with 95% Wilson "
        "intervals, over "
     << t.eval_episodes
     << " episodes per cell and split. MT: train instructions on MT-eval maps; ZSL: the 15 "
        "test instructions on ZSL-eval maps. *paper*: Chaplot et al. 2018, Table 1 "
        "(imitation learning, 100 episodes, ViZDoom).\n\n";
  md << (t.actions == "sample"
             ? "The networks act by sampling from their action probabilities (a coin of episode seed and step); "
               "the same networks acting greedily are in the second table.\n\n"
             : "The networks act greedily (the most probable action).\n\n");
  if (!t.command.empty()) md << "Command: `" << t.command << "`\n\n";

  md << "| model |";
  for (const std::string& mode : t.modes) md << " " << mode << " MT | " << mode << " ZSL | paper " << mode << " |";
  md << "\n|---|";
  for (size_t i = 0; i < t.modes.size(); ++i) md << "---|---|---|";
  md << "\n";
  for (auto& [algo, model] : rows_of(t)) {
    md << "| " << row_name(algo, model) << " |";
    for (const std::string& mode : t.modes) {
      const CellResult* c = find_cell(t, algo, model, mode);
      auto p = paper_number(algo, model, mode);
      md << " " << (c ? with_interval(c->mt) : "-") << " | " << (c ? with_interval(c->zsl) : "-") << " | "
         << (p ? fixed(p->mt) + " / " + fixed(p->zsl) : "-") << " |";
    }
    md << "\n";
  }
  if (!t.oracle.empty()) {
    // One variant for all modes, or each mode's in column order.
    std::string variant = t.oracle.front().variant;
    for (const OracleRow& r : t.oracle)
      if (r.variant != t.oracle.front().variant) variant.clear();
    if (variant.empty())
      for (const std::string& mode : t.modes)
        if (const OracleRow* o = find_oracle(t, mode)) variant += (variant.empty() ? "" : " / ") + o->variant;
    md << "| Oracle (" << variant << ", upper bound) |";
    for (const std::string& mode : t.modes) {
      const OracleRow* o = find_oracle(t, mode);
      md << " " << (o ? with_interval(o->mt) : "-") << " | " << (o ? with_interval(o->zsl) : "-") << " | - |";
    }
    md << "\n";
  }

  if (t.actions == "sample") {
    md << "\nThe same networks acting greedily, on the same maps:\n\n| model |";
    for (const std::string& mode : t.modes) md << " " << mode << " MT | " << mode << " ZSL |";
    md << "\n|---|";
    for (size_t i = 0; i < t.modes.size(); ++i) md << "---|---|";
    md << "\n";
    for (auto& [algo, model] : rows_of(t)) {
      md << "| " << row_name(algo, model) << " (greedy) |";
      for (const std::string& mode : t.modes) {
        const CellResult* c = find_cell(t, algo, model, mode);
        md << " " << (c ? with_interval(c->greedy_mt) : "-") << " | " << (c ? with_interval(c->greedy_zsl) : "-")
           << " |";
      }
      md << "\n";
    }
  }

  // What the targets ask, computed from the numbers of the first table.
  md << "\nChecks:\n\n";
  int at_least = 0, compared = 0;
  for (const CellResult& c : t.cells)
    if (auto p = paper_number(c.algo, c.model, c.mode)) {
      compared += 2;
      at_least += (c.mt.accuracy >= p->mt) + (c.zsl.accuracy >= p->zsl);
    }
  md << "- at least the paper's number: " << at_least << " of " << compared << " cell splits\n";
  for (const std::string& mode : t.modes) {
    double ga_sum = 0, concat_sum = 0;  // the "GA above Concat in each mode": the mode's mean
    int splits = 0;
    for (const char* algo : {"bc", "dagger"}) {
      const CellResult* ga = find_cell(t, algo, "ga", mode);
      const CellResult* concat = find_cell(t, algo, "concat", mode);
      if (!ga || !concat) continue;
      // Three places: 500 episodes tell 0.930 from 0.928, which two places would print as "0.93 > 0.93".
      md << "- " << row_name(algo, "") << "GA vs Concat, " << mode << ": MT " << fixed(ga->mt.accuracy, 3)
         << (ga->mt.accuracy > concat->mt.accuracy ? " > " : " <= ") << fixed(concat->mt.accuracy, 3) << ", ZSL "
         << fixed(ga->zsl.accuracy, 3) << (ga->zsl.accuracy > concat->zsl.accuracy ? " > " : " <= ")
         << fixed(concat->zsl.accuracy, 3) << "\n";
      ga_sum += ga->mt.accuracy + ga->zsl.accuracy;
      concat_sum += concat->mt.accuracy + concat->zsl.accuracy;
      splits += 2;
    }
    if (splits < 4) continue;  // one algorithm: its line says it
    md << "- GA vs Concat, " << mode << ", mean of its " << splits << " splits: " << fixed(ga_sum / splits, 3)
       << (ga_sum > concat_sum ? " > " : " <= ") << fixed(concat_sum / splits, 3) << "\n";
  }
  // A table's cells can come from several runs and machines (it takes finished cells as they are).
  std::map<std::string, int> ran;
  for (const CellResult& c : t.cells)
    if (!c.gemm.empty())
      ran["GEMM kernel " + c.gemm + " at " + std::to_string(c.threads) + (c.threads == 1 ? " thread" : " threads")]++;
  if (!ran.empty()) {
    md << "\nTrained with ";
    const char* sep = "";
    for (const auto& [how, cells] : ran) {
      md << sep << how << " (" << cells << (cells == 1 ? " cell)" : " cells)");
      sep = ", ";
    }
    md << ".\n";
  }
  if (t.wall_seconds > 0) md << "\nWall time of this run: " << fixed(t.wall_seconds / 60, 1) << " min";
  double cells_seconds = 0;
  for (const CellResult& c : t.cells) cells_seconds += c.wall_seconds;
  if (cells_seconds > 0) md << (t.wall_seconds > 0 ? "; " : "\n") << "cells' own time (summed over resumes): "
                            << fixed(cells_seconds / 60, 1) << " min";
  if (t.wall_seconds > 0 || cells_seconds > 0) md << ".\n";
  return md.str();
}

std::string to_csv(const TableResult& t) {
  std::ostringstream csv;
  csv << "algo,model,mode,split,episodes,successes,accuracy,ci_low,ci_high,paper,actions\n";
  auto row = [&](const std::string& algo, const std::string& model, const std::string& mode,
                 const char* split, const Score& s, std::optional<double> paper, const std::string& actions) {
    csv << algo << "," << model << "," << mode << "," << split << "," << s.episodes << "," << s.successes << ","
        << fixed(s.accuracy, 4) << "," << fixed(s.low, 4) << "," << fixed(s.high, 4) << ","
        << (paper ? fixed(*paper, 2) : "") << "," << actions << "\n";
  };
  for (auto& [algo, model] : rows_of(t))
    for (const std::string& mode : t.modes)
      if (const CellResult* c = find_cell(t, algo, model, mode)) {
        auto p = paper_number(algo, model, mode);
        row(algo, model, mode, "mt", c->mt, p ? std::optional<double>(p->mt) : std::nullopt, t.actions);
        row(algo, model, mode, "zsl", c->zsl, p ? std::optional<double>(p->zsl) : std::nullopt, t.actions);
        if (c->greedy_mt.episodes > 0)
          row(algo, model, mode, "mt", c->greedy_mt, p ? std::optional<double>(p->mt) : std::nullopt, "greedy");
        if (c->greedy_zsl.episodes > 0)
          row(algo, model, mode, "zsl", c->greedy_zsl, p ? std::optional<double>(p->zsl) : std::nullopt, "greedy");
      }
  for (const OracleRow& o : t.oracle) {
    row("oracle", o.variant, o.mode, "mt", o.mt, std::nullopt, "");
    row("oracle", o.variant, o.mode, "zsl", o.zsl, std::nullopt, "");
  }
  return csv.str();
}

json to_json(const TableResult& t) {
  json cells = json::array(), oracle = json::array();
  for (const CellResult& c : t.cells) cells.push_back(to_json(c));
  for (const OracleRow& o : t.oracle)
    oracle.push_back({{"mode", o.mode}, {"variant", o.variant}, {"mt", to_json(o.mt)}, {"zsl", to_json(o.zsl)}});
  return {{"name", t.name}, {"command", t.command}, {"eval_episodes", t.eval_episodes}, {"actions", t.actions},
          {"modes", t.modes},
          {"cells", cells}, {"oracle", oracle}, {"wall_seconds", t.wall_seconds}};
}

void write_table(const std::string& dir, const TableResult& t) {
  fs::create_directories(dir);
  dataset::write_file_atomically(fs::path(dir) / "accuracy.md", to_markdown(t));
  dataset::write_file_atomically(fs::path(dir) / "accuracy.csv", to_csv(t));
  dataset::write_file_atomically(fs::path(dir) / "accuracy.json", to_json(t).dump(2) + "\n");

  // Colour by row (algorithm and model), marker by mode: twelve curves stay readable.
  std::vector<Series> series;
  int row = 0;
  for (auto& [algo, model] : rows_of(t)) {
    for (size_t m = 0; m < t.modes.size(); ++m)
      if (const CellResult* c = find_cell(t, algo, model, t.modes[m]); c && !c->curve.empty()) {
        Series s;
        s.label = row_name(algo, model) + (t.modes.size() > 1 ? " " + t.modes[m] : "");
        s.colour = row;
        s.marker = static_cast<int>(m);
        for (size_t r = 0; r < c->curve.size(); ++r) {
          s.x.push_back(static_cast<double>(r + 1));
          s.y.push_back(c->curve[r]);
        }
        series.push_back(std::move(s));
      }
    ++row;
  }
  PlotOptions o;
  o.title = "MT accuracy after each round: " + t.name;
  fs::path png = fs::path(dir) / "learning_curve.png";
  fs::path tmp = fs::path(dir) / ("learning_curve.tmp-" + std::to_string(getpid()) + ".png");
  write_plot(tmp.string(), series, o);
  fs::rename(tmp, png);
}

// ---------------------------------------------------------------------------------------
// Presets.

EnvConfig ExperimentConfig::env_for(const std::string& mode) const {
  EnvConfig e = env;
  e.oracle_margin = oracle_margin.for_mode(mode);
  return e;
}

void ExperimentConfig::validate() const {
  auto fail = [&](const std::string& what) { throw std::invalid_argument("experiment " + quoted(name) + ": " + what); };
  auto check_members = [&](const char* key, const std::vector<std::string>& v, std::set<std::string> allowed) {
    if (v.empty()) fail(std::string(key) + " is empty");
    std::set<std::string> seen;
    for (const std::string& s : v) {
      if (!allowed.count(s)) fail(std::string(key) + " has unknown value " + quoted(s));
      if (!seen.insert(s).second) fail(std::string(key) + " lists " + quoted(s) + " twice");
    }
  };
  // "KEY must be A or B, not 'x'" for the keys that take one of two words.
  auto check_either = [&](const char* key, const std::string& v, const char* a, const char* b) {
    if (v != a && v != b) fail(std::string(key) + " must be " + a + " or " + b + ", not " + quoted(v));
  };
  check_members("algos", algos, {"bc", "dagger"});
  check_members("models", models, {"concat", "ga"});
  check_members("modes", modes, {"easy", "medium", "hard"});
  for (const std::string& mode : modes) {  // each mode's own values of the per-mode keys
    const int mode_rounds = rounds.for_mode(mode);
    if (mode_rounds < 1) fail("rounds must be at least 1, not " + std::to_string(mode_rounds) + " (" + mode + ")");
    const int episodes = episodes_per_round.for_mode(mode), mode_epochs = epochs.for_mode(mode);
    if (episodes < 1) fail("episodes_per_round must be at least 1, not " + std::to_string(episodes) + " (" + mode + ")");
    if (mode_epochs < 0) fail("epochs must not be negative, not " + std::to_string(mode_epochs) + " (" + mode + ")");
    const std::string variant = oracle.for_mode(mode);
    check_either("oracle", variant, "direct", "scan");
    try {
      env_for(mode).validate();
    } catch (const std::invalid_argument& e) {
      fail(std::string(e.what()) + " (" + mode + ")");
    }
    if (mirror.for_mode(mode) && variant != "direct")
      fail("mirror needs the direct oracle (the scan oracle's search turns are one-sided), " + mode + " has " +
           quoted(variant));
  }
  if (eval_episodes < 1) fail("eval_episodes must be at least 1");
  if (curve_eval_episodes < 0) fail("curve_eval_episodes must not be negative");
  if (seed >= (uint64_t{1} << 32)) fail("seed must be below 2^32");
  check_either("actions", actions, "greedy", "sample");
  check_either("learner_actions", learner_actions, "greedy", "sample");
  if (batch < 1) fail("batch must be at least 1");
  if (!(lr > 0) || !std::isfinite(lr)) fail("lr must be a positive number");
  if (!(lr_end >= 0) || !std::isfinite(lr_end)) fail("lr_end must be a positive number (or 0: a constant lr)");
  check_either("loss", loss, "huber", "cross-entropy");
  if (!(val_fraction >= 0 && val_fraction < 1)) fail("val_fraction must be in [0, 1)");
  if (!(relabel >= 0 && relabel <= 1)) fail("relabel must be in [0, 1]");
  if (frame_instructions < 1) fail("frame_instructions must be at least 1");
  check_either("relabel_draw", relabel_draw, "instruction", "object");
  env.validate();
}

namespace {

// One value when every mode has the same, else an object naming each mode.
template <typename T>
json per_mode_json(const std::vector<std::string>& modes, const PerMode<T>& key) {
  json by_mode = json::object();
  for (const std::string& mode : modes) by_mode[mode] = key.for_mode(mode);
  for (const json& v : by_mode)
    if (v != *by_mode.begin()) return by_mode;
  return by_mode.empty() ? json() : *by_mode.begin();
}

}  // namespace

json ExperimentConfig::to_json() const {
  const json rounds_json = per_mode_json(modes, rounds);
  const json episodes_json = per_mode_json(modes, episodes_per_round);
  const json epochs_json = per_mode_json(modes, epochs);
  const json oracle_json = per_mode_json(modes, oracle);
  const json margin_json = per_mode_json(modes, oracle_margin);
  const json mirror_json = per_mode_json(modes, mirror);
  const json repeats_json = per_mode_json(modes, drop_repeats);
  return {{"name", name}, {"algos", algos}, {"models", models}, {"modes", modes}, {"rounds", rounds_json},
          {"episodes_per_round", episodes_json}, {"epochs", epochs_json}, {"eval_episodes", eval_episodes},
          {"curve_eval_episodes", curve_eval_episodes}, {"seed", seed}, {"oracle", oracle_json}, {"oracle_margin", margin_json},
          {"actions", actions}, {"learner_actions", learner_actions}, {"batch", batch}, {"lr", lr},
          {"lr_end", lr_end}, {"loss", loss},
          {"mirror", mirror_json}, {"relabel", relabel},
          {"frame_instructions", frame_instructions}, {"relabel_draw", relabel_draw},
          {"previous_action", previous_action},
          {"drop_repeats", repeats_json}, {"val_fraction", val_fraction}, {"env", env.to_json()}};
}

namespace {

// An integer value of a preset's `key`. json::value would truncate 2.5 to 2 and wrap
// 4294967300 to 4 silently: both are refused here.
template <typename T>
T integer_value(const json& v, const char* key) {
  bool fits = v.is_number_integer();
  if (fits && v.is_number_unsigned())
    fits = v.get<uint64_t>() <= uint64_t(std::numeric_limits<T>::max());
  else if (fits)
    fits = v.get<int64_t>() >= int64_t(std::numeric_limits<T>::min()) &&
           (std::numeric_limits<T>::is_signed ? v.get<int64_t>() <= int64_t(std::numeric_limits<T>::max()) : true);
  if (!fits)
    throw std::invalid_argument(std::string("experiment config: ") + key + " must be a whole number in range, got " +
                                v.dump());
  return v.is_number_unsigned() ? T(v.get<uint64_t>()) : T(v.get<int64_t>());
}

// An integer key of a preset, or `fallback` when absent.
template <typename T>
T integer_key(const json& j, const char* key, T fallback) {
  return j.contains(key) ? integer_value<T>(j.at(key), key) : fallback;
}

// A key that takes one value for every mode, or an object naming each mode of `modes`.
template <typename T>
void read_per_mode(const json& j, const char* key, const std::vector<std::string>& modes, PerMode<T>& out,
                   const std::function<T(const json&)>& read) {
  if (!j.contains(key)) return;
  const json& v = j.at(key);
  if (!v.is_object()) {
    out = PerMode<T>(read(v));
    return;
  }
  std::map<std::string, T>& by_mode = out.by_mode;
  for (const auto& [mode, value] : v.items()) {
    if (std::find(modes.begin(), modes.end(), mode) == modes.end())
      throw std::invalid_argument(std::string("experiment config: ") + key + " names mode " + quoted(mode) +
                                  ", not in modes");
    by_mode[mode] = read(value);
  }
  for (const std::string& mode : modes)
    if (!by_mode.count(mode))
      throw std::invalid_argument(std::string("experiment config: ") + key + " gives nothing for mode " + quoted(mode));
}

// Reads a true/false value of `key`, refusing 1 or "yes" with a line that names the key.
std::function<bool(const json&)> boolean(const char* key) {
  return [key](const json& v) {
    if (!v.is_boolean()) throw std::invalid_argument(std::string("experiment config: ") + key + " must be true or false");
    return v.get<bool>();
  };
}

}  // namespace

ExperimentConfig ExperimentConfig::from_json(const json& j) {
  if (!j.is_object()) throw std::invalid_argument("experiment config must be a JSON object");
  ExperimentConfig c;
  static const std::set<std::string> keys = {
      "name", "description", "algos", "models", "modes", "rounds", "episodes_per_round", "epochs",
      "eval_episodes", "curve_eval_episodes", "seed", "oracle", "actions", "learner_actions", "batch", "lr",
      "lr_end", "loss", "mirror", "oracle_margin", "relabel", "frame_instructions", "relabel_draw", "previous_action", "drop_repeats", "val_fraction", "env",
      "expected_minutes"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!keys.count(it.key())) throw std::invalid_argument("experiment config has unknown key " + quoted(it.key()));
  try {
    c.name = j.value("name", c.name);
    c.algos = j.value("algos", c.algos);
    c.models = j.value("models", c.models);
    c.modes = j.value("modes", c.modes);
    read_per_mode<int>(j, "rounds", c.modes, c.rounds,
                       [](const json& v) { return integer_value<int>(v, "rounds"); });
    read_per_mode<int>(j, "episodes_per_round", c.modes, c.episodes_per_round,
                       [](const json& v) { return integer_value<int>(v, "episodes_per_round"); });
    read_per_mode<int>(j, "epochs", c.modes, c.epochs,
                       [](const json& v) { return integer_value<int>(v, "epochs"); });
    c.eval_episodes = integer_key(j, "eval_episodes", c.eval_episodes);
    c.curve_eval_episodes = integer_key(j, "curve_eval_episodes", c.curve_eval_episodes);
    c.seed = integer_key(j, "seed", c.seed);
    read_per_mode<std::string>(j, "oracle", c.modes, c.oracle,
                               [](const json& v) { return v.get<std::string>(); });
    read_per_mode<double>(j, "oracle_margin", c.modes, c.oracle_margin, [](const json& v) {
      if (!v.is_number()) throw std::invalid_argument("experiment config: oracle_margin must be a number");
      return v.get<double>();
    });
    c.actions = j.value("actions", c.actions);
    c.learner_actions = j.value("learner_actions", c.learner_actions);
    c.batch = integer_key(j, "batch", c.batch);
    c.lr = j.value("lr", c.lr);
    c.lr_end = j.value("lr_end", c.lr_end);
    c.loss = j.value("loss", c.loss);
    read_per_mode<bool>(j, "mirror", c.modes, c.mirror, boolean("mirror"));
    if (j.contains("previous_action")) c.previous_action = boolean("previous_action")(j.at("previous_action"));
    read_per_mode<bool>(j, "drop_repeats", c.modes, c.drop_repeats, boolean("drop_repeats"));
    c.val_fraction = j.value("val_fraction", c.val_fraction);
    c.relabel = j.value("relabel", c.relabel);
    c.frame_instructions = integer_key(j, "frame_instructions", c.frame_instructions);
    c.relabel_draw = j.value("relabel_draw", c.relabel_draw);
  } catch (const json::exception& e) {
    throw std::invalid_argument(std::string("experiment config: ") + e.what());
  }
  if (j.contains("env")) {
    // The per-mode key is the one a preset's oracles use (env_for): one inside env would be overridden.
    if (j.at("env").is_object() && j.at("env").contains("oracle_margin"))
      throw std::invalid_argument("experiment config: oracle_margin goes at the preset's top level (per mode), not in env");
    c.env = EnvConfig::from_json(j.at("env"));
  }
  c.validate();
  return c;
}

ExperimentConfig ExperimentConfig::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read experiment config " + path);
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {
    throw std::runtime_error(path + ": not valid JSON: " + e.what());
  }
  try {
    return from_json(j);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

}  // namespace raygate::eval
