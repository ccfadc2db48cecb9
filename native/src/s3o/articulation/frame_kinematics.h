// The kinematic tree of one frame with its derivatives, for analytic Jacobians that are
// shared between residuals (see energies/pose_cache.h): computing them once per frame and
// evaluation, instead of once per residual through autodiff, makes a posed residual a few
// times a hundred flops.
//
// For bone a and the i-th component of its angle-axis theta_a, every descendant b of a
// (a itself included) moves as
//   dG_b / d theta_{a,i} = S_{a,i} G_b,   S_{a,i} = G_parent(a) (dL_a / d theta_{a,i}) G_a^-1,
// with L_a = T(head_a) R_a T(-head_a) (the root: L_0 = G_0 = [R_0 | t_0]) and S_{a,i} a 3 x 4
// (its bottom row is 0). The root translation moves everything by the identity.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "s3o/articulation/skeleton.h"
#include "s3o/articulation/vertex_posing.h"

namespace s3o {

using Matrix34d = Eigen::Matrix<double, 3, 4>;

struct FrameKinematics {
  std::vector<Matrix34d> G;                 // B: canonical -> camera, [R_b | t_b]
  std::vector<std::array<Matrix34d, 3>> S;  // B x 3: S_{a,i} as above

  // Recomputes G and S from the frame's blocks (translation: 3; rotations: B x 3
  // row-major). The skeleton must satisfy Skeleton::Check(); no allocation after the first
  // call for a skeleton of the same size.
  void update(const Skeleton& skeleton, const double* translation, const double* rotations);
};

// A posed vertex and its Jacobians from the frame's kinematics (row-major 3 x 3 each):
// X = sum_k w_k G_{b_k} [x, 1]; dX/dt_0 is the identity (not written);
// dX_drotations[3 * 3 * m ...] = dX / d theta_{bones()[m]} for every m < posing.num_bones();
// dX_dx = sum_k w_k R_{b_k}. Either Jacobian pointer may be null.
void pose_vertex(const VertexPosing& posing, const FrameKinematics& kinematics, const double* x,
                 double* X, double* dX_drotations, double* dX_dx);

}  // namespace s3o
