#pragma once
// One accuracy over a table's seeds: how far the run moves with its seed, which the Wilson
// interval of one run (evaluation episodes only) does not say.
#include <nlohmann/json.hpp>
#include <vector>

namespace raygate::eval {

struct SeedSpread {
  int seeds = 0;  // how many values
  double mean = 0;
  double sd = 0;  // sample standard deviation (n - 1 in the denominator); 0 for one value
  double min = 0, max = 0;
};

// The spread of `values` (one per seed); all zero for none.
SeedSpread spread_of(const std::vector<double>& values);

nlohmann::json to_json(const SeedSpread& s);

}  // namespace raygate::eval
