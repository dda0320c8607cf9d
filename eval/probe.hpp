#pragma once
// A linear probe: which dimensions of a feature vector predict a binary attribute.
// L2-regularised logistic regression, fitted with Ceres' GradientProblemSolver (L-BFGS) on
// centred features. Not scaled by default: attention values share one scale ([0, 1]), and
// scaling would blow a nearly constant, uninformative dimension up to the size of one that
// swings from 0 to 1.
#include <string>
#include <vector>

namespace raygate::eval {

struct ProbeOptions {
  double l2 = 1e-2;        // lambda * ||w||^2 / 2 added to the mean log loss (bias not penalised)
  int max_iterations = 500;
  int top = 5;             // dimensions reported, by |weight|
  bool standardise = false;  // also divide each dimension by its standard deviation
};

struct ProbeFit {
  std::vector<double> weights;  // [D], on the centred (or standardised) features
  double bias = 0;
  double train_accuracy = 0;    // share of samples classified right (threshold 0.5)
  double loss = 0;              // final objective
  int positives = 0, samples = 0;
  std::vector<int> top_dims;    // dimensions by |weight|, largest first (options.top of them)
  bool converged = false;

  std::vector<double> mean, scale;  // [D]: z = (x - mean) / scale
  // P(y = 1 | x) for a new sample of D values.
  double probability(const std::vector<double>& x) const;
};

// Fits P(y = 1 | x) = sigmoid(w . z + b), z the centred (or standardised) x. features: [N][D] (each row
// the same D), labels: [N] of 0/1. Throws std::invalid_argument for empty or ragged input,
// or labels other than 0 and 1.
ProbeFit fit_probe(const std::vector<std::vector<double>>& features, const std::vector<int>& labels,
                   const ProbeOptions& options = {});

}  // namespace raygate::eval
