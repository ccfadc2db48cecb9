// A Ceres residual block before it is added to a problem: the cost function and its
// parameter blocks in order. The energies' builders return these; the controller adds
// them (with the loss it chooses) and keeps nothing else.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>

#include "s3o/core/error.h"

namespace s3o {

// The parameter blocks of one cost function, each listed once however many of its points
// share it: slot(p, size) is p's index among them, appended to `blocks` (and its size to
// `sizes`) the first time. Throws InputError for a missing (null) block.
class ParameterSlots {
 public:
  ParameterSlots(std::vector<double*>* blocks, std::vector<int32_t>* sizes)
      : blocks_(blocks), sizes_(sizes) {}
  int slot(double* p, int size) {
    if (p == nullptr) throw InputError("a residual's parameter block is missing");
    auto it = index_.find(p);
    if (it != index_.end()) return it->second;
    const int k = static_cast<int>(blocks_->size());
    index_[p] = k;
    blocks_->push_back(p);
    sizes_->push_back(size);
    return k;
  }

 private:
  std::map<double*, int> index_;
  std::vector<double*>* blocks_;
  std::vector<int32_t>* sizes_;
};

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
