// Logistic regression as a Ceres gradient problem: the mean log loss and its gradient are
// written by hand (a sum over samples), and L-BFGS minimises it.
#include "eval/probe.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include <ceres/ceres.h>

namespace raygate::eval {
namespace {

// Parameters: [w_0 .. w_{D-1}, b]. Objective: mean_i log(1 + exp(-s_i (w.z_i + b))) + l2/2 |w|^2,
// with s_i = +-1.
class LogisticLoss final : public ceres::FirstOrderFunction {
 public:
  LogisticLoss(const std::vector<std::vector<double>>& z, const std::vector<int>& y, double l2)
      : z_(z), y_(y), l2_(l2), dims_(static_cast<int>(z.front().size())) {}

  bool Evaluate(const double* p, double* cost, double* gradient) const override {
    const double n = static_cast<double>(z_.size());
    double total = 0;
    if (gradient) std::fill(gradient, gradient + dims_ + 1, 0.0);
    for (size_t i = 0; i < z_.size(); ++i) {
      double m = p[dims_];
      for (int d = 0; d < dims_; ++d) m += p[d] * z_[i][d];
      const double s = y_[i] ? 1.0 : -1.0;
      const double t = -s * m;
      // log(1 + e^t), stable for large |t|.
      total += t > 0 ? t + std::log1p(std::exp(-t)) : std::log1p(std::exp(t));
      if (gradient) {
        const double sig = 1.0 / (1.0 + std::exp(-t));  // d/dt log(1+e^t)
        const double g = -s * sig / n;
        for (int d = 0; d < dims_; ++d) gradient[d] += g * z_[i][d];
        gradient[dims_] += g;
      }
    }
    double reg = 0;
    for (int d = 0; d < dims_; ++d) {
      reg += p[d] * p[d];
      if (gradient) gradient[d] += l2_ * p[d];
    }
    *cost = total / n + 0.5 * l2_ * reg;
    return std::isfinite(*cost);
  }
  int NumParameters() const override { return dims_ + 1; }

 private:
  const std::vector<std::vector<double>>& z_;
  const std::vector<int>& y_;
  double l2_;
  int dims_;
};

}  // namespace

ProbeFit fit_probe(const std::vector<std::vector<double>>& x, const std::vector<int>& labels,
                   const ProbeOptions& options) {
  if (x.empty() || x.front().empty()) throw std::invalid_argument("probe: no samples or no dimensions");
  if (x.size() != labels.size())
    throw std::invalid_argument("probe: " + std::to_string(x.size()) + " samples but " +
                                std::to_string(labels.size()) + " labels");
  const size_t dims = x.front().size();
  for (const auto& row : x)
    if (row.size() != dims) throw std::invalid_argument("probe: samples of different lengths");
  for (int y : labels)
    if (y != 0 && y != 1) throw std::invalid_argument("probe: labels must be 0 or 1");
  if (!(options.l2 >= 0)) throw std::invalid_argument("probe: l2 must not be negative");

  // Centre (and, if asked, scale) each dimension; a constant one stays 0.
  const double n = static_cast<double>(x.size());
  std::vector<double> mean(dims, 0), sd(dims, 0);
  for (const auto& row : x)
    for (size_t d = 0; d < dims; ++d) mean[d] += row[d] / n;
  for (const auto& row : x)
    for (size_t d = 0; d < dims; ++d) sd[d] += (row[d] - mean[d]) * (row[d] - mean[d]) / n;
  // Variance below 1e-18 is rounding of a constant dimension, not signal.
  for (double& s : sd) s = s < 1e-18 ? 0.0 : options.standardise ? std::sqrt(s) : 1.0;
  std::vector<std::vector<double>> z(x.size(), std::vector<double>(dims));
  for (size_t i = 0; i < x.size(); ++i)
    for (size_t d = 0; d < dims; ++d) z[i][d] = sd[d] > 1e-12 ? (x[i][d] - mean[d]) / sd[d] : 0.0;

  std::vector<double> params(dims + 1, 0.0);
  ceres::GradientProblem problem(new LogisticLoss(z, labels, options.l2));
  ceres::GradientProblemSolver::Options solver;
  solver.line_search_direction_type = ceres::LBFGS;
  solver.max_num_iterations = options.max_iterations;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  ceres::GradientProblemSolver::Summary summary;
  ceres::Solve(solver, problem, params.data(), &summary);

  ProbeFit fit;
  fit.weights.assign(params.begin(), params.begin() + static_cast<long>(dims));
  fit.bias = params[dims];
  fit.loss = summary.final_cost;
  fit.converged = summary.termination_type == ceres::CONVERGENCE;
  fit.samples = static_cast<int>(x.size());
  fit.mean = mean;
  fit.scale = sd;
  int right = 0;
  for (size_t i = 0; i < z.size(); ++i) {
    double m = fit.bias;
    for (size_t d = 0; d < dims; ++d) m += fit.weights[d] * z[i][d];
    right += (m > 0) == (labels[i] == 1);
    fit.positives += labels[i];
  }
  fit.train_accuracy = right / n;
  std::vector<int> order(dims);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return std::abs(fit.weights[a]) > std::abs(fit.weights[b]); });
  order.resize(std::min<size_t>(dims, static_cast<size_t>(std::max(0, options.top))));
  fit.top_dims = order;
  return fit;
}

double ProbeFit::probability(const std::vector<double>& x) const {
  if (x.size() != weights.size()) throw std::invalid_argument("probe: sample has the wrong length");
  double m = bias;
  for (size_t d = 0; d < x.size(); ++d) m += scale[d] > 1e-12 ? weights[d] * (x[d] - mean[d]) / scale[d] : 0.0;
  return 1.0 / (1.0 + std::exp(-m));
}

}  // namespace raygate::eval
