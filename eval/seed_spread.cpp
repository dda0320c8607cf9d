// Mean, sample standard deviation and range of one accuracy over seeds.
#include "eval/seed_spread.hpp"

#include <algorithm>
#include <cmath>

namespace raygate::eval {

SeedSpread spread_of(const std::vector<double>& values) {
  SeedSpread s;
  s.seeds = static_cast<int>(values.size());
  if (values.empty()) return s;
  double sum = 0;
  for (double v : values) sum += v;
  s.mean = sum / s.seeds;
  double squares = 0;
  for (double v : values) squares += (v - s.mean) * (v - s.mean);
  s.sd = s.seeds > 1 ? std::sqrt(squares / (s.seeds - 1)) : 0;
  const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
  s.min = *lo;
  s.max = *hi;
  return s;
}

nlohmann::json to_json(const SeedSpread& s) {
  return {{"seeds", s.seeds}, {"mean", s.mean}, {"sd", s.sd}, {"min", s.min}, {"max", s.max}};
}

}  // namespace raygate::eval
