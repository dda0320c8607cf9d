#pragma once
// How far two checkpoints' weights are apart: the comparisons of a run under mpirun with a
// one-process run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "train/checkpoint.hpp"

namespace raygate {

// The largest absolute difference between two checkpoints' weights.
inline double max_difference(const std::string& a, const std::string& b) {
  const train::Checkpoint x = train::load_checkpoint(a), y = train::load_checkpoint(b);
  EXPECT_EQ(x.parameters.size(), y.parameters.size());
  double worst = 0;
  for (size_t i = 0; i < std::min(x.parameters.size(), y.parameters.size()); ++i)
    for (size_t k = 0; k < x.parameters[i].values.size(); ++k)
      worst = std::max(worst, std::abs(double(x.parameters[i].values[k]) - y.parameters[i].values[k]));
  return worst;
}

}  // namespace raygate
