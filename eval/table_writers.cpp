// The table's files: Markdown in the paper's layout, CSV, JSON and the learning-curve PNG;
// with several seeds, each cell's mean over seeds and their spread beside every seed's score.
#include "eval/table.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include <opencv2/core.hpp>

#include "base/atomic_file.hpp"
#include "eval/image_file.hpp"
#include "eval/plot.hpp"
#include "eval/seed_spread.hpp"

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

// A cell's results, one per seed finished, in the order of t.cells.
std::vector<const CellResult*> cells_of(const TableResult& t, const std::string& algo, const std::string& model,
                                        const std::string& mode) {
  std::vector<const CellResult*> found;
  for (const CellResult& c : t.cells)
    if (c.algo == algo && c.model == model && c.mode == mode) found.push_back(&c);
  return found;
}

bool several_seeds(const TableResult& t) { return t.seeds.size() > 1; }

using Split = Score CellResult::*;

// The spread over seeds of one split's accuracy (the seeds that scored it: greedy scores
// exist only for sampled tables).
SeedSpread spread_over(const std::vector<const CellResult*>& cells, Split split) {
  std::vector<double> values;
  for (const CellResult* c : cells)
    if ((c->*split).episodes > 0) values.push_back((c->*split).accuracy);
  return spread_of(values);
}

// "0.850 ± 0.071 (0.800-0.900)", and how many of the table's seeds when not all of them.
std::string with_spread(const SeedSpread& s, size_t table_seeds) {
  if (s.seeds == 0) return "n/a";
  const std::string of = std::to_string(s.seeds) + " of " + std::to_string(table_seeds) + " seeds";
  if (s.seeds == 1) return fixed(s.mean, 3) + " (" + of + ")";
  return fixed(s.mean, 3) + " ± " + fixed(s.sd, 3) + " (" + fixed(s.min, 3) + "-" + fixed(s.max, 3) +
         (static_cast<size_t>(s.seeds) < table_seeds ? "; " + of : "") + ")";
}

// A cell's entry for one split: its score with the Wilson interval for one seed, its seeds'
// mean and spread for several; "-" when it has not finished.
std::string cell_text(const TableResult& t, const std::vector<const CellResult*>& cells, Split split) {
  if (cells.empty()) return "-";
  return several_seeds(t) ? with_spread(spread_over(cells, split), t.seeds.size()) : with_interval(cells[0]->*split);
}

// The accuracy the checks compare: the mean over the seeds (the accuracy itself for one).
double mean_accuracy(const std::vector<const CellResult*>& cells, Split split) {
  return spread_over(cells, split).mean;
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
  for (const char* algo : kTableAlgos)
    for (const char* model : kTableModels)
      for (const CellResult& c : t.cells)
        if (c.algo == algo && c.model == model) {
          rows.emplace_back(algo, model);
          break;
        }
  return rows;
}

// The check line "GA above Concat in each mode at every seed": per seed whose GA and Concat
// cells of every algorithm in the mode have finished, the mean of their splits.
std::string ga_above_concat_by_seed(const TableResult& t, const std::string& mode) {
  std::string line;
  int above = 0, compared = 0;
  for (uint64_t seed : t.seeds) {
    double ga_sum = 0, concat_sum = 0;
    int splits = 0;
    bool complete = true;
    for (const char* algo : kTableAlgos) {
      const std::vector<const CellResult*> ga = cells_of(t, algo, "ga", mode), concat = cells_of(t, algo, "concat", mode);
      if (ga.empty() && concat.empty()) continue;  // an algorithm the table does not have
      auto at_seed = [&](const std::vector<const CellResult*>& cells) -> const CellResult* {
        for (const CellResult* c : cells)
          if (c->seed == seed) return c;
        return nullptr;
      };
      const CellResult *g = at_seed(ga), *c = at_seed(concat);
      if (!g || !c) {
        complete = false;
        break;
      }
      ga_sum += g->mt.accuracy + g->zsl.accuracy;
      concat_sum += c->mt.accuracy + c->zsl.accuracy;
      splits += 2;
    }
    if (!complete || splits == 0) continue;
    ++compared;
    above += ga_sum > concat_sum;
    line += (line.empty() ? "" : ", ") + std::string("seed ") + std::to_string(seed) + " " + fixed(ga_sum / splits, 3) +
            (ga_sum > concat_sum ? " > " : " <= ") + fixed(concat_sum / splits, 3);
  }
  if (compared == 0) return "";
  return "- GA vs Concat, " + mode + ", seed by seed (mean of the mode's splits): " + line + "; GA above at " +
         std::to_string(above) + " of " + std::to_string(compared) + (compared == 1 ? " seed\n" : " seeds\n");
}

}  // namespace

std::string to_markdown(const TableResult& t) {
  std::ostringstream md;
  md << "# Accuracy: " << t.name << "\n\n";
  if (several_seeds(t)) {
    std::string seeds;
    for (uint64_t s : t.seeds) seeds += (seeds.empty() ? "" : ", ") + std::to_string(s);
    md << "Share of episodes reaching the correct object within T = 30 steps, over " << t.eval_episodes
       << " episodes per cell, split and seed. Each cell ran once per seed (" << seeds
       << "); per cell and split: the mean over its seeds ± their sample standard deviation (n - 1 in the "
          "denominator), then the lowest and highest seed's share; each seed's share with its 95% Wilson "
          "interval is in accuracy.csv and accuracy.json. The oracle's row: at seed "
       << (t.oracle.empty() ? t.seeds.front() : t.oracle.front().seed)
       << "'s maps, with 95% Wilson intervals. MT: train instructions on MT-eval maps; ZSL: the 15 test "
          "instructions on ZSL-eval maps. *paper*: Chaplot et al. 2018, Table 1 (imitation learning, 100 "
          "episodes, ViZDoom).\n\n";
  } else {
    md << "Share of episodes reaching the correct object within T = 30 steps, with 95% Wilson "
          "intervals, over "
       << t.eval_episodes
       << " episodes per cell and split. MT: train instructions on MT-eval maps; ZSL: the 15 "
          "test instructions on ZSL-eval maps. *paper*: Chaplot et al. 2018, Table 1 "
          "(imitation learning, 100 episodes, ViZDoom).\n\n";
  }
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
      const std::vector<const CellResult*> c = cells_of(t, algo, model, mode);
      auto p = paper_number(algo, model, mode);
      md << " " << cell_text(t, c, &CellResult::mt) << " | " << cell_text(t, c, &CellResult::zsl) << " | "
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
        const std::vector<const CellResult*> c = cells_of(t, algo, model, mode);
        md << " " << cell_text(t, c, &CellResult::greedy_mt) << " | " << cell_text(t, c, &CellResult::greedy_zsl)
           << " |";
      }
      md << "\n";
    }
  }

  // What the targets ask, computed from the numbers of the first table.
  md << "\nChecks:\n\n";
  int at_least = 0, compared = 0;
  for (auto& [algo, model] : rows_of(t))
    for (const std::string& mode : t.modes) {
      const std::vector<const CellResult*> c = cells_of(t, algo, model, mode);
      auto p = paper_number(algo, model, mode);
      if (c.empty() || !p) continue;
      compared += 2;
      at_least += (mean_accuracy(c, &CellResult::mt) >= p->mt) + (mean_accuracy(c, &CellResult::zsl) >= p->zsl);
    }
  md << "- at least the paper's number: " << at_least << " of " << compared << " cell splits"
     << (several_seeds(t) ? " (the mean over seeds)" : "") << "\n";
  for (const std::string& mode : t.modes) {
    double ga_sum = 0, concat_sum = 0;  // the "GA above Concat in each mode": the mode's mean
    int splits = 0;
    for (const char* algo : kTableAlgos) {
      const std::vector<const CellResult*> ga = cells_of(t, algo, "ga", mode);
      const std::vector<const CellResult*> concat = cells_of(t, algo, "concat", mode);
      if (ga.empty() || concat.empty()) continue;
      const double ga_mt = mean_accuracy(ga, &CellResult::mt), ga_zsl = mean_accuracy(ga, &CellResult::zsl);
      const double concat_mt = mean_accuracy(concat, &CellResult::mt);
      const double concat_zsl = mean_accuracy(concat, &CellResult::zsl);
      // Three places: 500 episodes tell 0.930 from 0.928, which two places would print as "0.93 > 0.93".
      md << "- " << row_name(algo, "") << "GA vs Concat, " << mode << ": MT " << fixed(ga_mt, 3)
         << (ga_mt > concat_mt ? " > " : " <= ") << fixed(concat_mt, 3) << ", ZSL " << fixed(ga_zsl, 3)
         << (ga_zsl > concat_zsl ? " > " : " <= ") << fixed(concat_zsl, 3) << "\n";
      ga_sum += ga_mt + ga_zsl;
      concat_sum += concat_mt + concat_zsl;
      splits += 2;
    }
    if (splits < 4) continue;  // one algorithm: its line says it
    md << "- GA vs Concat, " << mode << ", mean of its " << splits << " splits: " << fixed(ga_sum / splits, 3)
       << (ga_sum > concat_sum ? " > " : " <= ") << fixed(concat_sum / splits, 3) << "\n";
    if (several_seeds(t)) md << ga_above_concat_by_seed(t, mode);
  }
  // A table's cells can come from several runs and machines (it takes finished cells as they are).
  std::map<std::string, int> ran;
  for (const CellResult& c : t.cells)
    if (!c.gemm.empty())
      ran["GEMM kernel " + c.gemm + " at " + std::to_string(c.threads) + (c.threads == 1 ? " thread" : " threads") +
          (c.ranks > 1 ? " on each of " + std::to_string(c.ranks) + " ranks" : "")]++;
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
  // seed: the row's seed, or "mean" for a cell's aggregate over its seeds (written with
  // several seeds), whose episodes and successes are summed and whose spread is in sd, min, max.
  csv << "algo,model,mode,split,episodes,successes,accuracy,ci_low,ci_high,paper,actions,seed,seeds,sd,min,max\n";
  auto start = [&](const std::string& algo, const std::string& model, const std::string& mode, const char* split) {
    csv << algo << "," << model << "," << mode << "," << split << ",";
  };
  auto row = [&](const std::string& algo, const std::string& model, const std::string& mode, const char* split,
                 const Score& s, const std::string& paper, const std::string& actions, uint64_t seed) {
    start(algo, model, mode, split);
    csv << s.episodes << "," << s.successes << "," << fixed(s.accuracy, 4) << "," << fixed(s.low, 4) << ","
        << fixed(s.high, 4) << "," << paper << "," << actions << "," << seed << ",1,,,\n";
  };
  auto aggregate = [&](const std::string& algo, const std::string& model, const std::string& mode, const char* split,
                       const std::vector<const CellResult*>& cells, Split score, const std::string& paper,
                       const std::string& actions) {
    const SeedSpread spread = spread_over(cells, score);
    if (spread.seeds == 0) return;
    int episodes = 0, successes = 0;
    for (const CellResult* c : cells) episodes += (c->*score).episodes, successes += (c->*score).successes;
    start(algo, model, mode, split);
    csv << episodes << "," << successes << "," << fixed(spread.mean, 4) << ",,," << paper << ","
        << actions << ",mean," << spread.seeds << "," << fixed(spread.sd, 4) << "," << fixed(spread.min, 4) << ","
        << fixed(spread.max, 4) << "\n";
  };
  for (auto& [algo, model] : rows_of(t))
    for (const std::string& mode : t.modes) {
      const std::vector<const CellResult*> cells = cells_of(t, algo, model, mode);
      if (cells.empty()) continue;
      auto p = paper_number(algo, model, mode);
      const std::string paper_mt = p ? fixed(p->mt, 2) : "", paper_zsl = p ? fixed(p->zsl, 2) : "";
      for (const CellResult* c : cells) {
        row(algo, model, mode, "mt", c->mt, paper_mt, t.actions, c->seed);
        row(algo, model, mode, "zsl", c->zsl, paper_zsl, t.actions, c->seed);
        if (c->greedy_mt.episodes > 0) row(algo, model, mode, "mt", c->greedy_mt, paper_mt, "greedy", c->seed);
        if (c->greedy_zsl.episodes > 0) row(algo, model, mode, "zsl", c->greedy_zsl, paper_zsl, "greedy", c->seed);
      }
      if (!several_seeds(t)) continue;
      aggregate(algo, model, mode, "mt", cells, &CellResult::mt, paper_mt, t.actions);
      aggregate(algo, model, mode, "zsl", cells, &CellResult::zsl, paper_zsl, t.actions);
      aggregate(algo, model, mode, "mt", cells, &CellResult::greedy_mt, paper_mt, "greedy");
      aggregate(algo, model, mode, "zsl", cells, &CellResult::greedy_zsl, paper_zsl, "greedy");
    }
  for (const OracleRow& o : t.oracle) {
    row("oracle", o.variant, o.mode, "mt", o.mt, "", "", o.seed);
    row("oracle", o.variant, o.mode, "zsl", o.zsl, "", "", o.seed);
  }
  return csv.str();
}

json to_json(const TableResult& t) {
  json cells = json::array(), oracle = json::array(), aggregate = json::array();
  for (const CellResult& c : t.cells) cells.push_back(to_json(c));
  for (const OracleRow& o : t.oracle)
    oracle.push_back({{"mode", o.mode}, {"variant", o.variant}, {"mt", to_json(o.mt)}, {"zsl", to_json(o.zsl)},
                      {"seed", o.seed}});
  // Each cell over its seeds (one entry per algo, model and mode, whatever the seed count).
  for (auto& [algo, model] : rows_of(t))
    for (const std::string& mode : t.modes) {
      const std::vector<const CellResult*> c = cells_of(t, algo, model, mode);
      if (c.empty()) continue;
      std::vector<uint64_t> seeds;
      for (const CellResult* one : c) seeds.push_back(one->seed);
      json a = {{"algo", algo}, {"model", model}, {"mode", mode}, {"seeds", seeds},
                {"mt", to_json(spread_over(c, &CellResult::mt))}, {"zsl", to_json(spread_over(c, &CellResult::zsl))}};
      if (spread_over(c, &CellResult::greedy_mt).seeds > 0) {
        a["greedy_mt"] = to_json(spread_over(c, &CellResult::greedy_mt));
        a["greedy_zsl"] = to_json(spread_over(c, &CellResult::greedy_zsl));
      }
      if (auto p = paper_number(algo, model, mode)) a["paper"] = {{"mt", p->mt}, {"zsl", p->zsl}};
      aggregate.push_back(a);
    }
  return {{"name", t.name}, {"command", t.command}, {"eval_episodes", t.eval_episodes}, {"actions", t.actions},
          {"modes", t.modes}, {"seeds", t.seeds},
          {"cells", cells}, {"aggregate", aggregate}, {"oracle", oracle}, {"wall_seconds", t.wall_seconds}};
}

std::vector<CurvePanel> curve_panels(const TableResult& t) {
  std::vector<CurvePanel> panels;
  for (const std::string& mode : t.modes) {
    CurvePanel panel;
    panel.options.title = several_seeds(t) ? mode + ": mean of " + std::to_string(t.seeds.size()) +
                                                 " seeds, band min-max"
                                           : mode + ": " + t.name;
    panel.options.width = t.modes.size() == 1 ? 900 : 640;
    int row = 0;
    for (auto& [algo, model] : rows_of(t)) {
      // Per round, over the seeds whose curve reaches it.
      std::vector<std::vector<double>> by_round;
      for (const CellResult* c : cells_of(t, algo, model, mode))
        for (size_t r = 0; r < c->curve.size(); ++r) {
          if (by_round.size() <= r) by_round.resize(r + 1);
          by_round[r].push_back(c->curve[r]);
        }
      if (!by_round.empty()) {
        Series s;
        s.label = row_name(algo, model);
        s.colour = row;
        s.marker = row;
        for (size_t r = 0; r < by_round.size(); ++r) {
          const SeedSpread spread = spread_of(by_round[r]);
          s.x.push_back(static_cast<double>(r + 1));
          s.y.push_back(spread.mean);
          s.low.push_back(spread.min);
          s.high.push_back(spread.max);
        }
        if (!several_seeds(t)) s.low.clear(), s.high.clear();
        panel.series.push_back(std::move(s));
      }
      ++row;
    }
    panels.push_back(std::move(panel));
  }
  return panels;
}

void write_table(const std::string& dir, const TableResult& t) {
  fs::create_directories(dir);
  write_file_atomically(fs::path(dir) / "accuracy.md", to_markdown(t));
  write_file_atomically(fs::path(dir) / "accuracy.csv", to_csv(t));
  write_file_atomically(fs::path(dir) / "accuracy.json", to_json(t).dump(2) + "\n");
  // One panel per mode side by side, coloured by row (algorithm and model).
  std::vector<cv::Mat> images;
  for (const CurvePanel& panel : curve_panels(t)) images.push_back(plot_lines(panel.series, panel.options));
  cv::Mat figure;
  if (images.empty()) {
    figure = plot_lines({}, PlotOptions());
  } else {
    cv::hconcat(images, figure);
  }
  write_image((fs::path(dir) / "learning_curve.png").string(), figure);
}

}  // namespace raygate::eval
