#pragma once
// The trainer suites' fixture: a scratch folder with synthetic datasets, the options the
// suites start from, and helpers to compare checkpoints.
#include <gtest/gtest.h>
#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sys/wait.h>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <set>
#include <sstream>
#include <nlohmann/json.hpp>
#include "tests/requirement.hpp"
#include "tests/scratch_test.hpp"
#include "bench/train_memory_bench.hpp"
#include "dataset/hdf5_file.hpp"
#include "generator/catalog.hpp"
#include "generator/episode.hpp"
#include "train/batches.hpp"
#include "train/checkpoint.hpp"
#include "train/learned_policy.hpp"
#include "train/model_state.hpp"
#include "train/nn/gemm.hpp"
#include "train/predict.hpp"
#include "train/trainer.hpp"
#include "tests/earlier_settings.hpp"

namespace raygate::train {

namespace fs = std::filesystem;
namespace h5 = dataset::h5;

inline constexpr int kH = 48, kW = 64;

class TrainerTest : public ScratchTest {
 protected:
  TrainerTest() : ScratchTest("trainer") {}

  // A dataset folder with `shards` shards of `episodes` x `steps` states.
  std::string dataset(const std::string& name, int shards = 1, int episodes = 6, int steps = 6, int h = kH,
                      int w = kW, uint64_t seed = 1) {
    const std::string d = path(name);
    for (int s = 0; s < shards; ++s) {
      bench::SyntheticDataOptions o{episodes, steps, h, w, seed + static_cast<uint64_t>(s) * 101};
      bench::write_synthetic_shard(d, "shard-" + std::to_string(s), o);
    }
    return d;
  }

  TrainOptions options(const std::string& data, const std::string& out) const {
    TrainOptions o;
    o.config = test::earlier_train_settings();
    o.data = {data};
    o.out = out;
    o.config.epochs = 2;
    o.config.batch = 8;
    // One thread: ctest runs suites side by side, and OpenMP's spinning workers slow to a
    // crawl on an oversubscribed machine. The determinism and resume tests use two.
    o.threads = 1;
    o.config.lr = 3e-4;
    o.config.val_fraction = 0.2;
    o.seed = 3;
    o.progress = false;
    return o;
  }
};

inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

inline bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// Every tensor (parameters and optimiser state) bit for bit.
inline void expect_same_tensors(const Checkpoint& a, const Checkpoint& b) {
  ASSERT_EQ(a.parameters.size(), b.parameters.size());
  for (size_t i = 0; i < a.parameters.size(); ++i) {
    EXPECT_EQ(a.parameters[i].name, b.parameters[i].name);
    EXPECT_EQ(0, std::memcmp(a.parameters[i].values.data(), b.parameters[i].values.data(),
                             a.parameters[i].values.size() * sizeof(float)))
        << a.parameters[i].name;
  }
  ASSERT_EQ(a.optimizer.size(), b.optimizer.size());
  for (const auto& [kind, tensors] : a.optimizer) {
    const auto& other = b.optimizer.at(kind);
    ASSERT_EQ(tensors.size(), other.size());
    for (size_t i = 0; i < tensors.size(); ++i) EXPECT_EQ(tensors[i].values, other[i].values) << kind << "/" << tensors[i].name;
  }
  EXPECT_EQ(a.optimizer_json, b.optimizer_json);
}

}  // namespace raygate::train
