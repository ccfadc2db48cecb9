#include "s3o/skeleton_update/bone_shifting.h"

#include <algorithm>
#include <cstdio>
#include <numeric>

#include "s3o/articulation/skinning.h"

namespace s3o {

SkeletonEdit shift_bones(const ArticulatedModel& model, const SkeletonUpdateOptions& options) {
  options.Check();
  model.Check();
  SkeletonEdit edit;
  edit.model = model;
  edit.origin.resize(model.skeleton.size());
  std::iota(edit.origin.begin(), edit.origin.end(), 0);
  const std::vector<std::vector<int>> part = dominated_vertices(model.weights);
  int moved = 0;
  double largest = 0;
  for (int b = 0; b < model.skeleton.size(); ++b) {
    if (part[b].empty()) continue;
    Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
    for (int n : part[b]) c += model.vertices.row(n);
    c /= static_cast<double>(part[b].size());
    const double d = (c - model.gaussians.centers.row(b)).norm();
    if (d > 0) {
      ++moved;
      largest = std::max(largest, d);
    }
    edit.model.gaussians.centers.row(b) = c;
  }
  if (options.recompute_weights)
    edit.model.weights = skinning_weights(model.vertices, edit.model.gaussians, options.skinning);
  if (moved > 0) {
    char line[128];
    std::snprintf(line, sizeof line, "shifted %d Gaussian centres (largest move %.3g)", moved,
                  largest);
    edit.changes.push_back(line);
  }
  edit.model.Check();
  return edit;
}

}  // namespace s3o
