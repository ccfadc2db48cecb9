// Robust losses for the data terms (ceres::LossFunction), chosen by name in options.
#pragma once

#include <string>

#include <ceres/loss_function.h>

namespace s3o {

struct LossOptions {
  std::string type = "cauchy";  // "none", "huber", "cauchy", "soft_l1"
  double scale = 1.0;           // residual size (pixels for flow) where robustness sets in
  void Check() const;           // throws InputError naming the setting
};

// A new loss (the caller, usually ceres::Problem, owns it); nullptr for "none" (plain
// least squares, which Ceres also spells nullptr).
ceres::LossFunction* make_loss(const LossOptions& options);

}  // namespace s3o
