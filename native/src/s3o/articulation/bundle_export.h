// The articulated model in the bundle's terms (../shared/BUNDLE.md): bones with heads and
// tails in canonical space, and per frame, per bone the transform canonical -> camera
// space, so that posed = sum_b W[n, b] G_b [X, 1] (LBS) and a child's head maps to the same
// point under its own and its parent's transform.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "s3o/articulation/kinematics.h"
#include "s3o/articulation/skeleton.h"
#include "s3o/bundle/bundle.h"

namespace s3o {

// The skeleton's bones as the bundle lists them (same order, names and parents).
std::vector<BundleBone> bundle_bones(const Skeleton& skeleton);

// bone_transforms of the bundle for T frames: T x B float 4 x 4, G_b of each frame.
// Throws as bone_transforms() does.
std::vector<std::vector<Eigen::Matrix4f>> bundle_bone_transforms(
    const Skeleton& skeleton, const std::vector<FramePose>& poses);

// A double N x 3 matrix as the bundle's float row-major N x 3 (vertices).
RowMatrixXf to_bundle_matrix(const Eigen::MatrixXd& M);

}  // namespace s3o
