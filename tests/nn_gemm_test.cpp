// nn::gemm through both kernels against a plain triple loop in double: every transpose case,
// accumulate, the convolutions' overlapping strided views (stride shorter than the row),
// one-row operands, tiny products; results independent of where the buffers sit; and the
// RAYGATE_GEMM override refused with one line when it names no kernel.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "tests/reliability_process.hpp"
#include "train/nn/gemm.hpp"

namespace raygate::train::nn {
namespace {

struct Case {
  bool trans_a, trans_b;
  int m, n, k, lda, ldb, ldc;
};

// A buffer big enough for `rows` rows of stride `stride` and width `cols`, read row by row.
size_t extent(int rows, int cols, int stride) { return rows == 0 ? 0 : static_cast<size_t>(rows - 1) * stride + cols; }

struct Operands {
  std::vector<float> a, b, c;
};

Operands random_operands(const Case& t, unsigned seed, int offset) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<float> uniform(-1, 1);
  Operands o;
  o.a.resize(offset + extent(t.trans_a ? t.k : t.m, t.trans_a ? t.m : t.k, t.lda));
  o.b.resize(offset + extent(t.trans_b ? t.n : t.k, t.trans_b ? t.k : t.n, t.ldb));
  o.c.resize(offset + extent(t.m, t.n, t.ldc));
  for (auto* v : {&o.a, &o.b, &o.c})
    for (float& x : *v) x = uniform(random);
  return o;
}

// The product in double, element by element, from the same (possibly overlapping) views.
std::vector<double> expected(const Case& t, const Operands& o, int offset, bool accumulate) {
  std::vector<double> c(static_cast<size_t>(t.m) * t.n);
  for (int i = 0; i < t.m; ++i)
    for (int j = 0; j < t.n; ++j) {
      double sum = accumulate ? o.c[offset + static_cast<size_t>(i) * t.ldc + j] : 0.0;
      for (int p = 0; p < t.k; ++p) {
        const double x = t.trans_a ? o.a[offset + static_cast<size_t>(p) * t.lda + i]
                                   : o.a[offset + static_cast<size_t>(i) * t.lda + p];
        const double y = t.trans_b ? o.b[offset + static_cast<size_t>(j) * t.ldb + p]
                                   : o.b[offset + static_cast<size_t>(p) * t.ldb + j];
        sum += x * y;
      }
      c[static_cast<size_t>(i) * t.n + j] = sum;
    }
  return c;
}

std::vector<float> run(GemmBackend backend, const Case& t, Operands o, int offset, bool accumulate) {
  gemm_with(backend, t.trans_a, t.trans_b, t.m, t.n, t.k, o.a.data() + offset, t.lda, o.b.data() + offset, t.ldb,
            o.c.data() + offset, t.ldc, accumulate);
  std::vector<float> c(static_cast<size_t>(t.m) * t.n);
  for (int i = 0; i < t.m; ++i)
    for (int j = 0; j < t.n; ++j)
      c[static_cast<size_t>(i) * t.n + j] = o.c[offset + static_cast<size_t>(i) * t.ldc + j];
  return c;
}

std::string describe(const Case& t) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s%s m=%d n=%d k=%d lda=%d ldb=%d ldc=%d", t.trans_a ? "T" : "N",
                t.trans_b ? "T" : "N", t.m, t.n, t.k, t.lda, t.ldb, t.ldc);
  return buf;
}

std::vector<Case> cases() {
  std::vector<Case> all;
  for (bool ta : {false, true})
    for (bool tb : {false, true}) {
      const int m = 37, n = 29, k = 53;
      const int a_cols = ta ? m : k, b_cols = tb ? k : n;
      all.push_back({ta, tb, m, n, k, a_cols, b_cols, n});               // packed
      all.push_back({ta, tb, m, n, k, a_cols + 5, b_cols + 3, n + 7});   // padded strides
      all.push_back({ta, tb, m, n, k, 16, b_cols, n});                   // A's rows overlap
      all.push_back({ta, tb, m, n, k, a_cols, 12, n});                   // B's rows overlap
      all.push_back({ta, tb, m, n, k, 16, 12, n});                       // both overlap
      all.push_back({ta, tb, 1, n, k, ta ? 1 : 0, b_cols, 0});           // one row of C
      all.push_back({ta, tb, 3, 4, 5, ta ? 3 : 5, tb ? 5 : 4, 4});       // tiny: plain loops
    }
  // The conv forward's shape (k = 2 kernel columns of Cb channels, stride Cb) and its weight
  // gradient (B's rows overlap along n).
  all.push_back({false, false, 40, 64, 2 * 96, 96, 64, 64});
  all.push_back({true, false, 64, 2 * 96, 40, 64, 96, 2 * 96 * 2});
  return all;
}

class GemmKernels : public ::testing::TestWithParam<GemmBackend> {};

TEST_P(GemmKernels, MatchTheTripleLoopOnEveryLayout) {
  unsigned seed = 1;
  for (const Case& t : cases())
    for (bool accumulate : {false, true}) {
      const Operands o = random_operands(t, ++seed, 0);
      const std::vector<double> want = expected(t, o, 0, accumulate);
      const std::vector<float> got = run(GetParam(), t, o, 0, accumulate);
      for (size_t i = 0; i < want.size(); ++i)
        ASSERT_NEAR(got[i], want[i], 1e-4 * (1 + t.k)) << describe(t) << " accumulate " << accumulate << " at " << i;
    }
}

TEST_P(GemmKernels, ResultsDoNotDependOnWhereTheBuffersSit) {
  unsigned seed = 100;
  for (const Case& t : cases()) {
    const Operands at0 = random_operands(t, ++seed, 0);
    for (int offset : {1, 3, 7}) {
      Operands shifted = random_operands(t, seed, offset);
      // The same values, `offset` floats further on.
      std::copy(at0.a.begin(), at0.a.end(), shifted.a.begin() + offset);
      std::copy(at0.b.begin(), at0.b.end(), shifted.b.begin() + offset);
      std::copy(at0.c.begin(), at0.c.end(), shifted.c.begin() + offset);
      EXPECT_EQ(run(GetParam(), t, at0, 0, true), run(GetParam(), t, shifted, offset, true))
          << describe(t) << " offset " << offset;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Both, GemmKernels, ::testing::Values(GemmBackend::eigen, GemmBackend::openblas),
                         [](const auto& info) { return std::string(gemm_backend_name(info.param)); });

// Runs raygate with RAYGATE_GEMM set (children inherit the environment).
reliability::Outcome run_with_gemm(const char* kernel, const std::vector<std::string>& args,
                                   const reliability::Scratch& scratch) {
  setenv("RAYGATE_GEMM", kernel, 1);
  reliability::Outcome o = reliability::run(args, scratch / kernel);
  unsetenv("RAYGATE_GEMM");
  return o;
}

TEST(GemmBackendChoice, ABadOverrideIsOneLineAndNonZero) {
  reliability::Scratch s("gemm-override");
  const reliability::Outcome o = run_with_gemm("mkl", {"model", "--model", "ga"}, s);
  EXPECT_NE(o.exit_code, 0) << o.describe();
  EXPECT_EQ(o.out, "");
  EXPECT_EQ(o.err, "raygate: error: RAYGATE_GEMM must be eigen or openblas, not 'mkl'\n");
}

TEST(GemmBackendChoice, BenchReportsTheKernelItMeasured) {
  reliability::Scratch s("gemm-bench");
  for (const char* name : {"eigen", "openblas"}) {
    const reliability::Outcome o = run_with_gemm(name,
                                                 {"bench", "infer", "--batch", "1", "--steps", "1", "--warmup", "0",
                                                  "--height", "56", "--width", "100", "--gemm-seconds", "0.01", "--json"},
                                                 s);
    EXPECT_TRUE(o.exited(0)) << o.describe();
    EXPECT_NE(o.out.find(std::string("\"gemm_backend\":\"") + name + "\""), std::string::npos) << o.out;
  }
}

}  // namespace
}  // namespace raygate::train::nn
