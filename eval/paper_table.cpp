// The paper's Table 1 (imitation learning), MT / ZSL (docs/world.md, "The task's facts"), its
// A3C GA row beside the recurrent network's cells, and the row names.
#include <map>

#include "eval/table.hpp"

namespace raygate::eval {

std::optional<PaperCell> paper_number(const std::string& algo, const std::string& model,
                                      const std::string& mode) {
  static const std::map<std::string, PaperCell> kA3cGa = {
      {"easy", {1.00, 0.81}}, {"medium", {0.89, 0.75}}, {"hard", {0.83, 0.73}}};
  static const std::map<std::string, std::map<std::string, PaperCell>> table = {
      {"bc concat", {{"easy", {0.86, 0.71}}, {"medium", {0.23, 0.15}}, {"hard", {0.20, 0.15}}}},
      {"bc ga", {{"easy", {0.97, 0.81}}, {"medium", {0.30, 0.23}}, {"hard", {0.36, 0.29}}}},
      {"dagger concat", {{"easy", {0.92, 0.73}}, {"medium", {0.45, 0.23}}, {"hard", {0.19, 0.13}}}},
      {"dagger ga", {{"easy", {0.94, 0.85}}, {"medium", {0.55, 0.40}}, {"hard", {0.29, 0.30}}}},
      // The recurrent network, by BC or DAgger, beside the paper's own agent of that network.
      {"bc ga-lstm", kA3cGa},
      {"dagger ga-lstm", kA3cGa},
  };
  auto row = table.find(algo + " " + model);
  if (row == table.end()) return std::nullopt;
  auto cell = row->second.find(mode);
  if (cell == row->second.end()) return std::nullopt;
  return cell->second;
}

std::string row_name(const std::string& algo, const std::string& model) {
  std::string a = algo == "bc" ? "BC" : algo == "dagger" ? "DAgger" : algo;
  std::string m = model == "ga" ? "GA" : model == "concat" ? "Concat" : model == "ga-lstm" ? "GA-LSTM" : model;
  return a + " " + m;
}


}  // namespace raygate::eval
