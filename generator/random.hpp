#pragma once
// A small, portable PRNG (splitmix64 seeding xoshiro256**): the same seed gives the same
// numbers on every platform, unlike std:: distributions.
#include <cstdint>

namespace raygate {

inline uint64_t splitmix64(uint64_t& x) {
  uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// A coin uniform in [0, 1) from (episode seed, step): two rounds of splitmix64, so
// neighbouring steps get unrelated coins. Each user has its own salt, so their coins differ.
inline double step_coin(uint64_t episode_seed, int step, uint64_t salt) {
  uint64_t x = episode_seed ^ salt;
  uint64_t h = splitmix64(x);
  x = h ^ (static_cast<uint64_t>(step) * 0xD1B54A32D192ED03ull);
  h = splitmix64(x);
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

class Random {
 public:
  explicit Random(uint64_t seed) {
    for (auto& s : s_) s = splitmix64(seed);
  }
  uint64_t next() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  // Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n), n > 0, without modulo bias.
  uint64_t below(uint64_t n) {
    const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
    uint64_t r;
    do r = next();
    while (r >= limit);
    return r % n;
  }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4];
};

}  // namespace raygate
