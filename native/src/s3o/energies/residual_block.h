// A Ceres residual block before it is added to a problem: the cost function and its
// parameter blocks in order. The energies' builders return these; the controller adds
// them (with the loss it chooses) and keeps nothing else.
#pragma once

#include <memory>
#include <vector>

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>

namespace s3o {

struct ResidualBlock {
  std::unique_ptr<ceres::CostFunction> cost;
  std::vector<double*> parameters;

  // Hands the cost function (and `loss`, which may be null) to `problem`, which then owns
  // them as its options say (by default it does; one loss may serve many blocks, Ceres
  // deletes it once).
  ceres::ResidualBlockId add_to(ceres::Problem* problem, ceres::LossFunction* loss = nullptr) {
    return problem->AddResidualBlock(cost.release(), loss, parameters);
  }
};

}  // namespace s3o
