// Derivative checks for the unit tests only (header-only, never in the library).
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>
#include <vector>

#include <ceres/cost_function.h>
#include <gtest/gtest.h>

namespace s3o::testing {

// Compares the cost function's Jacobians at `parameters` with central differences:
// |analytic - numeric| <= tolerance * max(1, |analytic|, |numeric|) for every entry, and
// every value finite.
// `before_evaluate` runs before every evaluation (e.g. PoseCache::update after a probe
// moved a pose block).
inline ::testing::AssertionResult jacobians_match_central_differences(
    const ceres::CostFunction& cost, const std::vector<double*>& parameters,
    double tolerance = 1e-5, const std::function<void()>& before_evaluate = {}) {
  auto evaluate = [&](double* r, double** J) {
    if (before_evaluate) before_evaluate();
    return cost.Evaluate(parameters.data(), r, J);
  };
  const int R = cost.num_residuals();
  const std::vector<int32_t>& sizes = cost.parameter_block_sizes();
  if (sizes.size() != parameters.size())
    return ::testing::AssertionFailure() << "wrong number of parameter blocks";
  std::vector<std::vector<double>> J(sizes.size());
  std::vector<double*> Jp(sizes.size());
  for (size_t k = 0; k < sizes.size(); ++k) {
    J[k].assign(R * sizes[k], std::nan(""));
    Jp[k] = J[k].data();
  }
  std::vector<double> r(R), rp(R), rm(R);
  if (!evaluate(r.data(), Jp.data()))
    return ::testing::AssertionFailure() << "the cost function failed to evaluate";
  for (double v : r)
    if (!std::isfinite(v)) return ::testing::AssertionFailure() << "non-finite residual";
  double worst = 0;
  std::ostringstream log;
  for (size_t k = 0; k < sizes.size(); ++k)
    for (int i = 0; i < sizes[k]; ++i) {
      double& x = parameters[k][i];
      const double x0 = x, h = 1e-6 * std::max(1.0, std::abs(x0));
      x = x0 + h;
      const bool okp = evaluate(rp.data(), nullptr);
      x = x0 - h;
      const bool okm = evaluate(rm.data(), nullptr);
      x = x0;
      if (before_evaluate) before_evaluate();
      if (!okp || !okm)
        return ::testing::AssertionFailure() << "evaluation failed near the probe point";
      for (int j = 0; j < R; ++j) {
        const double a = J[k][j * sizes[k] + i];
        const double n = (rp[j] - rm[j]) / (2 * h);
        if (!std::isfinite(a)) return ::testing::AssertionFailure() << "non-finite Jacobian";
        const double err = std::abs(a - n) / std::max({1.0, std::abs(a), std::abs(n)});
        if (err > worst) worst = err;
        if (err > tolerance)
          log << "block " << k << " param " << i << " residual " << j << ": analytic " << a
              << " numeric " << n << "\n";
      }
    }
  if (worst > tolerance)
    return ::testing::AssertionFailure() << "worst relative error " << worst << "\n" << log.str();
  return ::testing::AssertionSuccess() << "worst relative error " << worst;
}

}  // namespace s3o::testing
