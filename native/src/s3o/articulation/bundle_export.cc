#include "s3o/articulation/bundle_export.h"

namespace s3o {

std::vector<BundleBone> bundle_bones(const Skeleton& skeleton) {
  skeleton.Check();
  std::vector<BundleBone> out(skeleton.size());
  for (int b = 0; b < skeleton.size(); ++b) {
    out[b].name = skeleton.bones[b].name;
    out[b].parent = skeleton.bones[b].parent;
    out[b].head = skeleton.bones[b].head.cast<float>();
    out[b].tail = skeleton.bones[b].tail.cast<float>();
  }
  return out;
}

std::vector<std::vector<Eigen::Matrix4f>> bundle_bone_transforms(
    const Skeleton& skeleton, const std::vector<FramePose>& poses) {
  std::vector<std::vector<Eigen::Matrix4f>> out(poses.size());
  for (size_t t = 0; t < poses.size(); ++t) {
    const std::vector<Eigen::Matrix4d> G = bone_transforms(skeleton, poses[t]);
    out[t].reserve(G.size());
    for (const Eigen::Matrix4d& g : G) out[t].push_back(g.cast<float>());
  }
  return out;
}

RowMatrixXf to_bundle_matrix(const Eigen::MatrixXd& M) { return M.cast<float>(); }

}  // namespace s3o
