#include "s3o/skeleton_update/bone_shifting.h"

#include <algorithm>
#include <cstdio>
#include <numeric>
#include <string>

#include "s3o/articulation/skinning.h"
#include "s3o/core/error.h"

namespace s3o {

SkeletonEdit shift_bones(const ArticulatedModel& model, const SkeletonUpdateOptions& options,
                         const std::vector<int>& motion_part) {
  options.Check();
  model.Check();
  const int B = model.skeleton.size();
  if (!motion_part.empty() && static_cast<int>(motion_part.size()) != model.num_vertices())
    throw InputError("the motion parts name " + std::to_string(motion_part.size()) +
                     " vertices for a mesh of " + std::to_string(model.num_vertices()));
  for (int b : motion_part)
    if (b < -1 || b >= B) throw InputError("a motion part names a bone the skeleton does not have");
  SkeletonEdit edit;
  edit.model = model;
  edit.origin.resize(B);
  std::iota(edit.origin.begin(), edit.origin.end(), 0);
  // The part of each bone: the vertices it dominates, or those its motion part names.
  const std::vector<int> dominant = dominant_bones(model.weights);
  std::vector<std::vector<int>> part(B);
  int handed = 0;  // vertices a motion part takes from their dominant bone
  for (int n = 0; n < model.num_vertices(); ++n) {
    const int b = !motion_part.empty() && motion_part[n] >= 0 ? motion_part[n] : dominant[n];
    handed += b != dominant[n];
    part[b].push_back(n);
  }
  int moved = 0;
  double largest = 0;
  for (int b = 0; b < B; ++b) {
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
  if (handed > 0)
    edit.changes.push_back("motion parts: " + std::to_string(handed) +
                           " vertices follow another bone than the one that holds them");
  edit.model.Check();
  return edit;
}

}  // namespace s3o
