// The table's records: scores and cells as JSON (cells/*/result.json, accuracy.json), and the
// oracle row's progress line.
#include "eval/table.hpp"

namespace raygate::eval {
using nlohmann::json;

std::string oracle_line(const OracleRow& row) {
  return "oracle (" + row.variant + ") " + row.mode + ": MT " + std::to_string(row.mt.accuracy).substr(0, 5) +
         ", ZSL " + std::to_string(row.zsl.accuracy).substr(0, 5);
}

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
            {"run_dir", c.run_dir}, {"seed", c.seed}};
  if (c.greedy_mt.episodes > 0) j["greedy_mt"] = to_json(c.greedy_mt);
  if (c.greedy_zsl.episodes > 0) j["greedy_zsl"] = to_json(c.greedy_zsl);
  if (auto p = paper_number(c.algo, c.model, c.mode)) j["paper"] = {{"mt", p->mt}, {"zsl", p->zsl}};
  if (!c.gemm.empty()) j["ran"] = {{"gemm", c.gemm}, {"threads", c.threads}, {"finished", c.finished}};
  if (!c.gemm.empty() && c.ranks > 1) j["ran"]["ranks"] = c.ranks;  // one process's records stay as they were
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
  c.seed = j.value("seed", uint64_t{0});  // cells of earlier versions: their record's key has it
  if (j.contains("greedy_mt")) c.greedy_mt = score_from_json(j.at("greedy_mt"));
  if (j.contains("greedy_zsl")) c.greedy_zsl = score_from_json(j.at("greedy_zsl"));
  if (j.contains("ran")) {
    const json& ran = j.at("ran");
    c.gemm = ran.value("gemm", std::string());
    c.threads = ran.value("threads", 0);
    c.finished = ran.value("finished", std::string());
    c.ranks = ran.value("ranks", 1);
  }
  return c;
}

}  // namespace raygate::eval
