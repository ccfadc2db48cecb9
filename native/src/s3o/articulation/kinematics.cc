#include "s3o/articulation/kinematics.h"

#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "s3o/core/error.h"

namespace s3o {

namespace {

Eigen::Matrix3d rotation_from_angle_axis(const Eigen::Vector3d& aa) {
  const double angle = aa.norm();
  // Below this the axis is meaningless and the rotation is the identity to double precision.
  if (angle < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, aa / angle).toRotationMatrix();
}

}  // namespace

std::vector<Eigen::Matrix4d> bone_transforms(const Skeleton& skeleton, const FramePose& pose) {
  skeleton.Check();
  const int B = skeleton.size();
  if (pose.num_bones() != B)
    throw InputError("the pose has " + std::to_string(pose.num_bones()) +
                     " bone rotations but the skeleton has " + std::to_string(B) + " bones");
  if (!pose.translation.allFinite() || !pose.rotations.allFinite())
    throw InputError("the pose has non-finite values");
  std::vector<Eigen::Matrix4d> G(B, Eigen::Matrix4d::Identity());
  G[0].topLeftCorner<3, 3>() = rotation_from_angle_axis(pose.rotations.row(0).transpose());
  G[0].topRightCorner<3, 1>() = pose.translation;
  for (int b = 1; b < B; ++b) {
    const Eigen::Vector3d h = skeleton.bones[b].head;
    Eigen::Matrix4d local = Eigen::Matrix4d::Identity();
    const Eigen::Matrix3d R = rotation_from_angle_axis(pose.rotations.row(b).transpose());
    local.topLeftCorner<3, 3>() = R;
    local.topRightCorner<3, 1>() = h - R * h;
    G[b] = G[skeleton.bones[b].parent] * local;
  }
  return G;
}

Eigen::Matrix4d to_matrix(const RigidTransform<double>& G) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) M(i, j) = G.R[3 * i + j];
    M(i, 3) = G.t[i];
  }
  return M;
}

FramePose root_pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, int num_bones) {
  if (num_bones < 1) throw InputError("a pose needs at least one bone");
  if (!R.allFinite() || !t.allFinite() ||
      (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
      std::abs(R.determinant() - 1) > 1e-6)
    throw InputError("the root motion must be a rotation and a finite translation");
  FramePose pose(num_bones);
  const Eigen::AngleAxisd aa(R);
  pose.rotations.row(0) = (aa.angle() * aa.axis()).transpose();
  pose.translation = t;
  return pose;
}

Eigen::MatrixXd pose_vertices(const Eigen::MatrixXd& V, const Eigen::MatrixXd& W,
                              const std::vector<Eigen::Matrix4d>& G) {
  const int N = static_cast<int>(V.rows());
  const int B = static_cast<int>(G.size());
  if (N > 0 && V.cols() != 3) throw InputError("vertices must be an N x 3 matrix");
  if (W.rows() != N || (N > 0 && W.cols() != B))
    throw InputError("skin weights are " + std::to_string(W.rows()) + " x " +
                     std::to_string(W.cols()) + " but there are " + std::to_string(N) +
                     " vertices and " + std::to_string(B) + " bone transforms");
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(N, 3);
  for (int b = 0; b < B; ++b) {
    const Eigen::Matrix3d R = G[b].topLeftCorner<3, 3>();
    const Eigen::Vector3d t = G[b].topRightCorner<3, 1>();
    for (int n = 0; n < N; ++n) {
      const double w = W(n, b);
      if (w == 0) continue;  // W is sparse (top 4)
      out.row(n) += w * (R * V.row(n).transpose() + t).transpose();
    }
  }
  return out;
}

}  // namespace s3o
