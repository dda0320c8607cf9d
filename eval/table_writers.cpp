// The table's files: Markdown in the paper's layout, CSV, JSON and the learning-curve PNG.
#include "eval/table.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "base/atomic_file.hpp"
#include "eval/plot.hpp"

namespace raygate::eval {
namespace fs = std::filesystem;
using nlohmann::json;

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
  write_file_atomically(fs::path(dir) / "accuracy.md", to_markdown(t));
  write_file_atomically(fs::path(dir) / "accuracy.csv", to_csv(t));
  write_file_atomically(fs::path(dir) / "accuracy.json", to_json(t).dump(2) + "\n");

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
  write_plot((fs::path(dir) / "learning_curve.png").string(), series, o);
}

}  // namespace raygate::eval
