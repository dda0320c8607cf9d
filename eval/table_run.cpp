// The grid runner of eval/table.hpp: one resumable BC/DAgger run per cell, MT and ZSL at the
// end, the oracle's row, and the table files rewritten after every cell.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>

#include "base/atomic_file.hpp"
#include "base/error_text.hpp"
#include "base/mpi_job.hpp"
#include "eval/accuracy.hpp"
#include "eval/checkpoint_accuracy.hpp"
#include "eval/table.hpp"
#include "oracle/oracle.hpp"
#include "train/dagger.hpp"
#include "train/nn/gemm.hpp"
#include "train/nn/threads.hpp"

namespace raygate::eval {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Now in UTC to the minute, e.g. 2026-12-18T05:40Z.
std::string utc_minute() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%MZ", &utc);
  return text;
}

void say(bool on, const std::string& text) {
  if (on) std::fprintf(stderr, "table: %s\n", text.c_str());
}

Score score_of(const AccuracyReport& r) {
  return {static_cast<int>(r.episodes), static_cast<int>(r.successes), r.accuracy, r.ci_low, r.ci_high};
}

void write_json(const fs::path& path, const json& j) { write_file_atomically(path, j.dump(2) + "\n"); }

std::optional<json> read_json_if(const fs::path& path) {
  if (!fs::exists(path)) return std::nullopt;
  std::ifstream in(path);
  json j = json::parse(in, nullptr, false);
  if (j.is_discarded()) return std::nullopt;  // rewritten below
  return j;
}

// What the final scores of a cell or an oracle row depend on beyond its run dir. env: an
// oracle row's mode env (its margin); a cell's is the preset's, its options carrying the
// mode's margin, so cells cached before oracle_margin existed stay valid too.
json eval_key(const ExperimentConfig& c, const EnvConfig& env) {
  return {{"schema", train::kRecordSchema}, {"eval_episodes", c.eval_episodes}, {"seed", c.seed},
          {"env", env.to_json()}, {"actions", c.actions}};
}

// A recorded eval_key of any schema as the current one's: version 1 left actions out when greedy.
json migrate_eval_key(json key) {
  if (!key.is_object() || key.value("schema", 1) >= train::kRecordSchema) return key;
  if (!key.contains("actions")) key["actions"] = "greedy";
  key["schema"] = train::kRecordSchema;
  return key;
}

// Whether a cell's or an oracle row's record was made with this key and these options;
// `why` says what differs when it was not.
bool same_record(const json& record, const json& key, const json& options, std::string& why) {
  try {
    if (migrate_eval_key(record.value("key", json())) != key) {
      why = "evaluated otherwise";
      return false;
    }
    if (!options.is_null() && train::migrate_options_record(record.value("options", json())) != options) {
      why = "trained with other options";
      return false;
    }
  } catch (const std::invalid_argument& e) {
    why = e.what();
    return false;
  }
  return true;
}

struct CellSpec {
  std::string algo, model, mode;
  uint64_t seed;
};

// The cells seed by seed (a whole table per seed, so the first seed's is complete early),
// then mode by mode in the paper's row order.
std::vector<CellSpec> cell_grid(const ExperimentConfig& c) {
  std::vector<CellSpec> grid;
  for (uint64_t seed : c.cell_seeds())
    for (const std::string& mode : c.modes)
      for (const char* algo : kTableAlgos)
        for (const char* model : kTableModels)
          if (std::count(c.algos.begin(), c.algos.end(), algo) && std::count(c.models.begin(), c.models.end(), model))
            grid.push_back({algo, model, mode, seed});
  return grid;
}

constexpr char kSeedMark[] = "-s";  // before the seed in a cell's name

}  // namespace

std::string cell_name(const std::string& algo, const std::string& model, const std::string& mode) {
  return algo + "-" + model + "-" + mode;
}

std::string cell_name(const ExperimentConfig& c, const std::string& algo, const std::string& model,
                      const std::string& mode, uint64_t seed) {
  return cell_name(algo, model, mode) + (seed == c.seed ? "" : kSeedMark + std::to_string(seed));
}

std::vector<std::string> cell_names(const ExperimentConfig& c) {
  std::vector<std::string> names;
  for (const CellSpec& s : cell_grid(c)) names.push_back(cell_name(c, s.algo, s.model, s.mode, s.seed));
  return names;
}

std::string cell_folder(const ExperimentConfig& c, const std::string& wanted) {
  const std::vector<std::string> names = cell_names(c);
  if (std::count(names.begin(), names.end(), wanted)) return wanted;
  const std::string at_seed = kSeedMark + std::to_string(c.seed);
  if (wanted.size() > at_seed.size() && wanted.compare(wanted.size() - at_seed.size(), at_seed.size(), at_seed) == 0) {
    const std::string plain = wanted.substr(0, wanted.size() - at_seed.size());
    if (std::count(names.begin(), names.end(), plain)) return plain;
  }
  std::string all;
  for (const std::string& n : names) all += (all.empty() ? "" : ", ") + n;
  throw std::invalid_argument("no cell " + wanted + " in preset " + quoted(c.name) + " (its cells: " + all + ")");
}

bool TableRunOptions::may_train(const std::string& cell) const {
  if (finished_only) return false;
  if (only_cells.empty()) return true;
  for (const std::string& wanted : only_cells)
    if (cell_folder(config, wanted) == cell) return true;
  return false;
}

train::DaggerOptions cell_options(const ExperimentConfig& c, const std::string& algo, const std::string& model,
                                  const std::string& mode, const std::string& run_dir, int threads, bool progress) {
  train::DaggerOptions o;
  o.algo = train::parse_imitation_algo(algo);
  o.model = train::parse_model_kind(model);
  o.mode = parse_mode(mode);
  o.rounds = c.rounds.for_mode(mode);
  o.episodes_per_round = c.episodes_per_round.for_mode(mode);
  o.seed = c.seed;
  o.oracle = c.oracle.for_mode(mode);
  o.env = c.env_for(mode);
  o.train = c.train.for_mode(mode);
  if (train::is_recurrent(o.model)) o.train = o.train.whole_episodes();  // docs/experiments.md, "models"
  o.threads = threads;
  o.out_dir = run_dir;
  o.progress = progress;
  return o;
}

namespace {

// A cell of the grid with everything its run and record need.
struct CellPlan {
  ExperimentConfig cs;  // the preset at the cell's seed: its run, its evaluation maps and its record's key
  std::string algo, model, mode, name, label;
  fs::path run_dir;
  train::DaggerOptions dagger;
};

CellPlan plan_cell(const TableRunOptions& options, const std::vector<CellSpec>& grid, size_t k) {
  const ExperimentConfig& c = options.config;
  CellPlan p{c.at_seed(grid[k].seed), grid[k].algo, grid[k].model, grid[k].mode, "", "", {}, {}};
  p.name = cell_name(c, p.algo, p.model, p.mode, p.cs.seed);
  p.run_dir = fs::path(options.out_dir) / "cells" / p.name;
  p.label = "cell " + std::to_string(k + 1) + "/" + std::to_string(grid.size()) + " " + row_name(p.algo, p.model) +
            " " + p.mode + (c.cell_seeds().size() > 1 ? " seed " + std::to_string(p.cs.seed) : "");
  p.dagger = cell_options(p.cs, p.algo, p.model, p.mode, p.run_dir.string(), options.threads, options.progress);
  const std::string bc = first_round_source(c, p.name);
  if (!bc.empty()) p.dagger.first_round_from = (fs::path(options.out_dir) / "cells" / bc).string();
  return p;
}

// Trains the planned cell (resuming its run), evaluates it and records its result.json, at
// rank 0 of job() alone: the other ranks of a group trained with it and return nullopt.
std::optional<CellResult> train_planned(const TableRunOptions& options, const CellPlan& p, const std::string& by) {
  const ExperimentConfig& c = options.config;
  const bool writer = mpi::job().rank == 0;
  const bool progress = options.progress && writer;
  say(progress, p.label + ": " + std::to_string(p.dagger.rounds) + " rounds of " +
                    std::to_string(p.dagger.episodes_per_round) + " episodes, " +
                    std::to_string(p.dagger.train.epochs) + " epochs each" + (by.empty() ? "" : ", " + by));
  train::RoundEvaluator curve;
  if (c.curve_eval_episodes > 0)
    curve = [&](const std::string& checkpoint, int) {
      CheckpointEval e;
      e.env = c.env;
      e.mode = parse_mode(p.mode);
      e.split = Split::Train;
      e.episodes = static_cast<uint64_t>(c.curve_eval_episodes);
      e.seed = p.cs.seed;
      e.threads = options.threads;
      return evaluate_checkpoint(checkpoint, e).to_json();
    };
  const train::DaggerResult run = train::run_dagger(p.dagger, curve);
  if (!writer) return std::nullopt;  // rank 0 of the group evaluates and records the cell

  const auto eval_start = Clock::now();
  CheckpointEval e;
  e.env = c.env;
  e.mode = parse_mode(p.mode);
  e.episodes = static_cast<uint64_t>(c.eval_episodes);
  e.seed = p.cs.seed;
  e.threads = options.threads;
  CellResult cell;
  cell.algo = p.algo;
  cell.model = p.model;
  cell.mode = p.mode;
  cell.seed = p.cs.seed;
  // The learning curve above is always greedy; the final scores use the preset's rule,
  // and with sampling the greedy scores on the same maps as well.
  e.actions = train::parse_action_choice(c.actions);
  e.split = Split::Train;
  cell.mt = score_of(evaluate_checkpoint(run.final_checkpoint, e));
  e.split = Split::Test;
  cell.zsl = score_of(evaluate_checkpoint(run.final_checkpoint, e));
  if (e.actions != train::ActionChoice::greedy) {
    e.actions = train::ActionChoice::greedy;
    e.split = Split::Train;
    cell.greedy_mt = score_of(evaluate_checkpoint(run.final_checkpoint, e));
    e.split = Split::Test;
    cell.greedy_zsl = score_of(evaluate_checkpoint(run.final_checkpoint, e));
  }
  for (const train::RoundRecord& r : run.rounds) {
    if (r.eval.is_object() && r.eval.contains("accuracy")) cell.curve.push_back(r.eval["accuracy"].get<double>());
    cell.wall_seconds += r.seconds;
  }
  cell.wall_seconds += since(eval_start);
  cell.run_dir = fs::relative(p.run_dir, options.out_dir).string();
  cell.gemm = train::nn::gemm_backend_name(train::nn::gemm_backend());
  cell.threads = train::nn::threads_for(options.threads);
  cell.ranks = mpi::job().size;
  cell.finished = utc_minute();
  write_json(p.run_dir / "result.json", {{"schema", train::kRecordSchema}, {"key", eval_key(p.cs, p.cs.env)},
                                         {"options", p.dagger.to_json()}, {"cell", to_json(cell)}});
  say(progress, p.label + ": MT " + std::to_string(cell.mt.accuracy).substr(0, 5) + ", ZSL " +
                    std::to_string(cell.zsl.accuracy).substr(0, 5) + " (" +
                    std::to_string(static_cast<int>(cell.wall_seconds)) + " s)");
  return cell;
}

}  // namespace

std::string first_round_source(const ExperimentConfig& c, const std::string& cell) {
  if (!std::count(c.algos.begin(), c.algos.end(), "bc")) return "";
  for (const CellSpec& s : cell_grid(c))
    if (s.algo == "dagger" && cell_name(c, s.algo, s.model, s.mode, s.seed) == cell)
      return cell_name(c, "bc", s.model, s.mode, s.seed);
  return "";
}

std::optional<CellResult> train_cell(const TableRunOptions& options, const std::string& cell, const std::string& by,
                                     bool copy_first_round) {
  const std::vector<CellSpec> grid = cell_grid(options.config);
  const std::vector<std::string> names = cell_names(options.config);
  const size_t k = static_cast<size_t>(std::find(names.begin(), names.end(), cell_folder(options.config, cell)) -
                                       names.begin());
  fs::create_directories(fs::path(options.out_dir) / "cells");
  CellPlan p = plan_cell(options, grid, k);
  if (!copy_first_round) p.dagger.first_round_from.clear();
  return train_planned(options, p, by);
}

TableResult run_table(const TableRunOptions& options) {
  const ExperimentConfig& c = options.config;
  c.validate();
  for (const std::string& wanted : options.only_cells) cell_folder(c, wanted);  // throws for a cell it has not
  const auto start = Clock::now();
  fs::create_directories(fs::path(options.out_dir) / "cells");
  write_json(fs::path(options.out_dir) / "experiment.json", c.to_json());

  TableResult t;
  t.name = c.name;
  t.command = options.command;
  t.eval_episodes = c.eval_episodes;
  t.actions = c.actions;
  t.modes = c.modes;
  t.seeds = c.cell_seeds();

  // The oracle's row first: cheap, and an upper bound to read the cells against.
  for (const std::string& mode : c.modes) {
    const fs::path file = fs::path(options.out_dir) / ("oracle-" + mode + ".json");
    auto cached = read_json_if(file);
    const std::string variant = c.oracle.for_mode(mode);
    const EnvConfig mode_env = c.env_for(mode);
    const json key = eval_key(c, mode_env);
    OracleRow row;
    std::string why;
    if (cached && same_record(*cached, key, json(), why) && cached->value("variant", "") == variant) {
      row.mode = mode;
      row.variant = variant;
      row.mt = score_from_json(cached->at("mt"));
      row.zsl = score_from_json(cached->at("zsl"));
      row.seed = c.seed;
    } else {
      Oracle oracle(mode_env, parse_oracle_variant(variant));
      EvalOptions e;
      e.config = mode_env;
      e.mode = parse_mode(mode);
      e.episodes = static_cast<uint64_t>(c.eval_episodes);
      e.seed = c.seed;
      e.threads = options.threads;
      e.split = Split::Train;
      const AccuracyReport mt = evaluate_accuracy(e, oracle);
      e.split = Split::Test;
      const AccuracyReport zsl = evaluate_accuracy(e, oracle);
      row = {mode, variant, score_of(mt), score_of(zsl), c.seed};
      write_json(file, {{"schema", train::kRecordSchema}, {"key", key}, {"mode", mode}, {"variant", variant},
                        {"mt", to_json(row.mt)}, {"zsl", to_json(row.zsl)}});
    }
    say(options.progress, oracle_line(row));
    t.oracle.push_back(row);
  }

  // The cells, seed by seed, mode by mode, in the paper's row order.
  const std::vector<CellSpec> grid = cell_grid(c);
  for (size_t k = 0; k < grid.size(); ++k) {
    const CellPlan p = plan_cell(options, grid, k);
    auto cached = read_json_if(p.run_dir / "result.json");
    std::string why;
    if (cached && same_record(*cached, eval_key(p.cs, p.cs.env), p.dagger.to_json(), why)) {
      CellResult cell = cell_from_json(cached->at("cell"));
      cell.seed = p.cs.seed;  // its key's: records of earlier versions leave it out of the cell
      say(options.progress, p.label + kFinishedEarlier + " (MT " + std::to_string(cell.mt.accuracy).substr(0, 5) +
                                ", ZSL " + std::to_string(cell.zsl.accuracy).substr(0, 5) + ")");
      t.cells.push_back(cell);
      continue;
    }
    const std::string stale = cached ? "; its result.json was " + why : "";
    if (options.finished_only) {
      say(options.progress, p.label + kLeftOut + " (--finished-only" + stale + ")");
      continue;
    }
    if (!options.may_train(p.name)) {
      say(options.progress, p.label + kLeftOut + " (not a --cell" + stale + ")");
      continue;
    }
    t.cells.push_back(*train_planned(options, p, ""));
    t.wall_seconds = since(start);
    if (options.write_files) write_table(options.out_dir, t);  // a partial table is already useful
  }
  t.wall_seconds = since(start);
  if (options.write_files) write_table(options.out_dir, t);
  return t;
}

}  // namespace raygate::eval
