#pragma once
// PyTorch's default initialisations, drawn from our seeded portable PRNG (so the same seed
// gives the same weights everywhere; the values are not PyTorch's own random stream):
//   Conv2d / Linear weight and bias: U(-1/sqrt(fan_in), 1/sqrt(fan_in))
//     (kaiming_uniform_ with a = sqrt(5) reduces to this bound);
//   GRU: every tensor U(-1/sqrt(H), 1/sqrt(H));   Embedding: N(0, 1).
#include <cmath>

#include "generator/random.hpp"
#include "train/nn/parameter.hpp"

namespace raygate::train::nn {

template <class T>
void init_uniform(Parameter<T>& p, double bound, Random& rng) {
  for (T& v : p.value) v = static_cast<T>(rng.uniform(-bound, bound));
}

// Standard normal by Box-Muller (both values of each pair used).
template <class T>
void init_normal(Parameter<T>& p, Random& rng) {
  for (size_t i = 0; i < p.value.size(); i += 2) {
    const double u1 = 1.0 - rng.uniform(), u2 = rng.uniform();  // u1 in (0, 1]
    const double r = std::sqrt(-2.0 * std::log(u1)), a = 2.0 * M_PI * u2;
    p.value[i] = static_cast<T>(r * std::cos(a));
    if (i + 1 < p.value.size()) p.value[i + 1] = static_cast<T>(r * std::sin(a));
  }
}

// A Linear's weight, then its bias, U(-1/sqrt(in), 1/sqrt(in)).
template <class L>
void init_linear(L& linear, Random& rng) {
  const double bound = 1.0 / std::sqrt(static_cast<double>(linear.in()));
  init_uniform(linear.weight, bound, rng);
  init_uniform(linear.bias, bound, rng);
}

}  // namespace raygate::train::nn
