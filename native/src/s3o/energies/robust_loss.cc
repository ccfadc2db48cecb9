#include "s3o/energies/robust_loss.h"

#include <cmath>

#include "s3o/core/error.h"

namespace s3o {

void LossOptions::Check() const {
  require(type == "none" || type == "huber" || type == "cauchy" || type == "soft_l1",
          "loss type must be none, huber, cauchy or soft_l1 (got '" + type + "')");
  require(scale > 0 && std::isfinite(scale), "loss scale must be positive");
}

ceres::LossFunction* make_loss(const LossOptions& options) {
  options.Check();
  if (options.type == "huber") return new ceres::HuberLoss(options.scale);
  if (options.type == "cauchy") return new ceres::CauchyLoss(options.scale);
  if (options.type == "soft_l1") return new ceres::SoftLOneLoss(options.scale);
  return nullptr;
}

}  // namespace s3o
