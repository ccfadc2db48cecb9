// Motion as a kinematic tree (paper 3.3 "Blend Skinning", eq. 4, with joints that never
// come apart). Per frame: the root's rigid motion relative to the camera (rotation R_0 and
// translation t_0) and one rotation R_b per bone about its head (its joint), in canonical
// coordinates. The global transform of bone b, canonical space -> camera space:
//   G_0 = [R_0 | t_0],   G_b = G_parent(b) * T(head_b) * R_b * T(-head_b).
// A child's head is a fixed point of T(head) R T(-head), so G_child and G_parent map it to
// the same point: the bundle's --strict-kinematic holds by construction.
// Eq. 4's X^t = T_0 (sum_b W_b T_b) X^0 is the same as sum_b W_b G_b X^0, because G_0 is
// affine and the weights of a vertex sum to 1; we pose with the global G_b (what a
// Blender armature and the bundle's bone_transforms carry).
//
// Rotations are angle-axis 3-vectors (ceres/rotation.h). The templated functions below
// work with double and ceres::Jet, for autodiff cost functors; bone_transforms() is a
// plain double version built on Eigen, kept separate so that each checks the other.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <ceres/rotation.h>

#include "s3o/articulation/skeleton.h"

namespace s3o {

using RowMatrixX3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

// The motion parameters of one frame. Memory layout is stable so that Ceres can take the
// blocks directly: translation_block() (3) and rotation_block(b) (3 each).
struct FramePose {
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();  // t_0, camera space
  // B x 3 angle-axis. Row 0: R_0, the root's rotation relative to the camera; row b > 0:
  // R_b, bone b's rotation about its head, applied before its parent's transform.
  RowMatrixX3d rotations;

  FramePose() = default;
  // The identity motion (every G_b = I) of a skeleton with `num_bones` bones.
  explicit FramePose(int num_bones) : rotations(RowMatrixX3d::Zero(num_bones, 3)) {}

  int num_bones() const { return static_cast<int>(rotations.rows()); }
  double* translation_block() { return translation.data(); }
  double* rotation_block(int b) { return rotations.data() + 3 * b; }
  const double* rotation_block(int b) const { return rotations.data() + 3 * b; }
};

// y = R x + t with R row-major; T is double or a ceres::Jet.
template <typename T>
struct RigidTransform {
  T R[9];
  T t[3];
};

template <typename T>
void transform_point(const RigidTransform<T>& G, const T* x, T* y) {
  for (int i = 0; i < 3; ++i)
    y[i] = G.R[3 * i] * x[0] + G.R[3 * i + 1] * x[1] + G.R[3 * i + 2] * x[2] + G.t[i];
}

// G_0 = [R(angle_axis) | translation].
template <typename T>
void root_transform(const T* angle_axis, const T* translation, RigidTransform<T>* G) {
  ceres::AngleAxisToRotationMatrix(angle_axis, ceres::RowMajorAdapter3x3(G->R));
  for (int i = 0; i < 3; ++i) G->t[i] = translation[i];
}

// G = parent * T(head) R(angle_axis) T(-head): rotation R_p R, translation
// R_p (head - R head) + t_p.
template <typename T, typename H>
void child_transform(const RigidTransform<T>& parent, const T* angle_axis, const H* head,
                     RigidTransform<T>* G) {
  T R[9];
  ceres::AngleAxisToRotationMatrix(angle_axis, ceres::RowMajorAdapter3x3(R));
  T local_t[3];
  for (int i = 0; i < 3; ++i)
    local_t[i] = T(head[i]) - (R[3 * i] * T(head[0]) + R[3 * i + 1] * T(head[1]) +
                               R[3 * i + 2] * T(head[2]));
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      G->R[3 * i + j] = parent.R[3 * i] * R[j] + parent.R[3 * i + 1] * R[3 + j] +
                        parent.R[3 * i + 2] * R[6 + j];
    G->t[i] = parent.R[3 * i] * local_t[0] + parent.R[3 * i + 1] * local_t[1] +
              parent.R[3 * i + 2] * local_t[2] + parent.t[i];
  }
}

// Global transforms of every bone. rotations[b] points at bone b's angle-axis (3);
// G has skeleton.size() entries. The skeleton must satisfy Skeleton::Check().
template <typename T>
void forward_kinematics(const Skeleton& skeleton, const T* translation,
                        const T* const* rotations, RigidTransform<T>* G) {
  root_transform(rotations[0], translation, &G[0]);
  for (int b = 1; b < skeleton.size(); ++b)
    child_transform(G[skeleton.bones[b].parent], rotations[b], skeleton.bones[b].head.data(),
                    &G[b]);
}

// The double version: G_b as 4 x 4 matrices (B), canonical -> camera space.
// Throws Error for an invalid skeleton, InputError when the pose has another bone count
// or non-finite values.
std::vector<Eigen::Matrix4d> bone_transforms(const Skeleton& skeleton, const FramePose& pose);

Eigen::Matrix4d to_matrix(const RigidTransform<double>& G);

// The pose of `num_bones` bones whose root moves rigidly by y = R x + t (R a rotation
// matrix) and whose other bones are at rest. A similarity s R x + t (such as the coarse
// phase's camera guess) projects exactly as R x + t / s, a pinhole being blind to a
// uniform scale about its centre, so pass t / s for it.
// Throws InputError unless R is a finite rotation (orthonormal, determinant 1, to 1e-6).
FramePose root_pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, int num_bones);

// Linear blend skinning: posed[n] = sum_b W[n, b] (G_b [V[n], 1])[:3].
// V: N x 3 canonical vertices; W: N x B; G: B transforms. Returns N x 3.
// Throws InputError when the shapes do not agree.
Eigen::MatrixXd pose_vertices(const Eigen::MatrixXd& V, const Eigen::MatrixXd& W,
                              const std::vector<Eigen::Matrix4d>& G);

}  // namespace s3o
