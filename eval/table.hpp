#pragma once
// The paper's accuracy table (Table 1, imitation learning): a grid of cells
// (algorithm x model x mode), each trained by the BC/DAgger loop and evaluated on MT (train
// instructions, MT-eval maps) and ZSL (test instructions, ZSL-eval maps), plus the oracle's
// accuracy per mode as an upper bound. Writers give Markdown (our numbers with 95% Wilson
// intervals, the paper's beside them), CSV, JSON and the learning-curve PNG. A preset of
// several seeds runs every cell once per seed; the Markdown then gives each cell's mean over
// seeds with their spread, the CSV and JSON every seed's score as well.
#include <algorithm>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/plot.hpp"
#include "eval/preset.hpp"
#include "generator/config.hpp"
#include "train/dagger.hpp"

namespace raygate::eval {

// An accuracy over episodes with its 95% Wilson interval.
struct Score {
  int episodes = 0;
  int successes = 0;
  double accuracy = 0, low = 0, high = 0;
};
nlohmann::json to_json(const Score& s);
Score score_from_json(const nlohmann::json& j);

// The table's algorithms and models, in the paper's row order (the recurrent network last).
inline constexpr const char* kTableAlgos[] = {"bc", "dagger"};
inline constexpr const char* kTableModels[] = {"concat", "ga", "ga-lstm"};

// The paper's number for a cell: MT and ZSL accuracy (Table 1; for ga-lstm the paper's A3C GA
// agent), or nullopt when the paper has none (an unknown algorithm, model or mode).
struct PaperCell {
  double mt = 0, zsl = 0;
};
std::optional<PaperCell> paper_number(const std::string& algo, const std::string& model,
                                      const std::string& mode);

struct CellResult {
  std::string algo;   // "bc" | "dagger"
  std::string model;  // "concat" | "ga" | "ga-lstm"
  std::string mode;   // "easy" | "medium" | "hard"
  Score mt, zsl;
  std::vector<double> curve;  // MT accuracy after each round (round 1..R)
  double wall_seconds = 0;    // training + evaluation time of the cell (summed over resumes)
  std::string run_dir;
  // With sampled actions: the same networks on the same maps acting greedily (the
  // paper's way); episodes == 0 when the table itself is greedy.
  Score greedy_mt, greedy_zsl;
  // How it ran, for a table put together from cells of several runs or machines: the GEMM
  // kernel and thread count (training is bitwise reproducible for a fixed pair) and when it
  // finished (UTC, e.g. 2026-12-18T05:40Z). Empty for cells of earlier versions.
  std::string gemm;
  int threads = 0;  // per rank
  std::string finished;
  uint64_t seed = 0;  // the run and evaluation seed
  int ranks = 1;      // > 1: trained data-parallel by that many ranks (mpirun), within float rounding of one
};
nlohmann::json to_json(const CellResult& c);
CellResult cell_from_json(const nlohmann::json& j);

struct OracleRow {
  std::string mode;
  std::string variant;  // "direct" | "scan"
  Score mt, zsl;
  uint64_t seed = 0;  // whose evaluation maps: the preset's `seed`
};

struct TableResult {
  std::string name;             // the experiment's name
  std::string command;          // the command that produced it, for the Markdown header
  int eval_episodes = 0;
  std::string actions = "greedy";  // how the learned policies acted: greedy | sample
  std::vector<std::string> modes;  // column order
  // The preset's seeds; with more than one, a cell is its seeds' CellResults (same algo,
  // model and mode) and the Markdown shows their mean and spread.
  std::vector<uint64_t> seeds;
  std::vector<CellResult> cells;
  std::vector<OracleRow> oracle;
  double wall_seconds = 0;
};

// "BC Concat", "DAgger GA": the paper's row names.
std::string row_name(const std::string& algo, const std::string& model);

// The progress line of an oracle row: "oracle (direct) easy: MT 1.000, ZSL 1.000".
std::string oracle_line(const OracleRow& row);

std::string to_markdown(const TableResult& t);
std::string to_csv(const TableResult& t);
nlohmann::json to_json(const TableResult& t);
// The learning-curve figure, one panel per mode (in t.modes' order), one series per row
// (algorithm and model): the MT accuracy after each round, with several seeds their mean per
// round and a band from the lowest to the highest seed's.
struct CurvePanel {
  PlotOptions options;
  std::vector<Series> series;
};
std::vector<CurvePanel> curve_panels(const TableResult& t);

// Writes accuracy.md, accuracy.csv, accuracy.json and learning_curve.png (curve_panels side
// by side) into dir
// (created if missing); each file atomically (temporary sibling, then rename).
void write_table(const std::string& dir, const TableResult& t);

// Running the grid. Layout of out_dir:
//   cells/<algo>-<model>-<mode>/   the cell's BC/DAgger run dir (train/dagger.hpp; resumable)
//   cells/<algo>-<model>-<mode>-s<seed>/   the same at another of the preset's seeds
//   cells/<name>/result.json       the cell's final MT/ZSL scores (written last)
//   oracle-<mode>.json             the oracle's MT/ZSL scores
//   accuracy.md|csv|json, learning_curve.png   rewritten after every cell
// A rerun skips every cell whose result.json matches the config, and resumes a cell whose
// run was killed from its last finished round.
struct TableRunOptions {
  ExperimentConfig config;
  std::string out_dir;
  int threads = 0;        // 0: all cores
  bool progress = true;   // progress lines on stderr
  std::string command;    // for the Markdown header
  // Train nothing: the table of the cells finished earlier, the others left out ("-" in a row
  // that has other cells). For a table kept as its cells' result files (docs/tables/full)
  // while cells are still to run.
  bool finished_only = false;
  // Train only these cells (names as in cells/, e.g. "dagger-ga-hard", "dagger-ga-hard-s2";
  // cell_folder); the others are left out unless finished earlier, as with finished_only.
  // Empty: every cell. A name that is not a cell of the preset is an error.
  std::vector<std::string> only_cells;
  // Write accuracy.md|csv|json and the learning curve (after every cell and at the end).
  // run_table_jobs turns it off for its listing and final passes and writes once itself.
  bool write_files = true;

  // Whether this run may train `cell` (a name as in cells/): not with finished_only, and
  // only a listed cell when only_cells is given.
  bool may_train(const std::string& cell) const;
};

TableResult run_table(const TableRunOptions& options);

// The BC cell whose round 1 DAgger cell `cell` copies (train/dagger.hpp, first_round_from)
// when that has finished it; "" for a BC cell or a preset without BC.
std::string first_round_source(const ExperimentConfig& c, const std::string& cell);

// One cell as run_table trains it: its run (resumed from its last round), then evaluated and
// recorded in cells/<name>/result.json. Under an mpi::Group of several ranks they train it
// data-parallel and the group's rank 0 alone evaluates and records it; the others return
// nullopt. `by` is added to its first progress line ("" in one process). copy_first_round:
// whether a DAgger cell may copy its BC cell's round 1 (first_round_source).
std::optional<CellResult> train_cell(const TableRunOptions& options, const std::string& cell, const std::string& by,
                                     bool copy_first_round);

// What run_table says of a cell it does not train, after the cell's label; run_table_jobs
// leaves these lines of a cell's process out, since they are about the other cells.
inline constexpr char kFinishedEarlier[] = ": finished earlier";
inline constexpr char kLeftOut[] = ": not finished, left out";

// A cell's name at the preset's `seed`, as its folder in cells/: "dagger-ga-hard".
std::string cell_name(const std::string& algo, const std::string& model, const std::string& mode);
// A cell's name at `seed`: the name above at the preset's `seed` (so the cells of a table
// recorded before "seeds" existed are found as they are), "dagger-ga-hard-s2" at another.
std::string cell_name(const ExperimentConfig& c, const std::string& algo, const std::string& model,
                      const std::string& mode, uint64_t seed);

// The preset's cells in the table's order (seed by seed in the order of `seeds`, then mode by
// mode, BC before DAgger, Concat before GA), named as their folders in cells/.
std::vector<std::string> cell_names(const ExperimentConfig& c);

// The folder name of the cell `--cell wanted` names: a name of cell_names, or one at the
// preset's `seed` with its seed spelled out ("dagger-ga-hard-s1" for "dagger-ga-hard").
// Throws std::invalid_argument listing the preset's cells for any other.
std::string cell_folder(const ExperimentConfig& c, const std::string& wanted);

// The BC/DAgger run of one cell: the preset's settings, with the mode's own value of each
// per-mode key (rounds, episodes_per_round, oracle, oracle_margin, the training settings).
train::DaggerOptions cell_options(const ExperimentConfig& c, const std::string& algo, const std::string& model,
                                  const std::string& mode, const std::string& run_dir, int threads, bool progress);

}  // namespace raygate::eval
