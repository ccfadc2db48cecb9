// Temporal smoothness of the motion parameters (the paper's motion regulariser): the root
// translation and every bone rotation change little from frame to frame.
// First order (velocity):     r = weight * (b - a),              r = weight * log(R_a^T R_b)
// Second order (acceleration): r = weight * (a - 2 b + c),       r = weight * (log(R_b^T R_c) - log(R_a^T R_b))
// for blocks a, b, c of frames t - 1, t, t + 1 (or t, t + 1). Rotations are compared as
// rotations (relative angle-axis), not as angle-axis vectors, so a turn through pi costs
// what it is.
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

#include "s3o/energies/residual_block.h"

namespace s3o {

// The angle-axis of R(a)^T R(b).
template <typename T>
void relative_rotation(const T* a, const T* b, T* out) {
  T qa[4], qb[4], q[4];
  ceres::AngleAxisToQuaternion(a, qa);
  ceres::AngleAxisToQuaternion(b, qb);
  const T qa_inverse[4] = {qa[0], -qa[1], -qa[2], -qa[3]};
  ceres::QuaternionProduct(qa_inverse, qb, q);
  ceres::QuaternionToAngleAxis(q, out);
}

struct TranslationVelocityCost {
  double weight = 1.0;
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    for (int i = 0; i < 3; ++i) r[i] = T(weight) * (b[i] - a[i]);
    return true;
  }
};

struct TranslationAccelerationCost {
  double weight = 1.0;
  template <typename T>
  bool operator()(const T* a, const T* b, const T* c, T* r) const {
    for (int i = 0; i < 3; ++i) r[i] = T(weight) * (a[i] - T(2) * b[i] + c[i]);
    return true;
  }
};

struct RotationVelocityCost {
  double weight = 1.0;
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    relative_rotation(a, b, r);
    for (int i = 0; i < 3; ++i) r[i] *= T(weight);
    return true;
  }
};

struct RotationAccelerationCost {
  double weight = 1.0;
  template <typename T>
  bool operator()(const T* a, const T* b, const T* c, T* r) const {
    T ab[3], bc[3];
    relative_rotation(a, b, ab);
    relative_rotation(b, c, bc);
    for (int i = 0; i < 3; ++i) r[i] = T(weight) * (bc[i] - ab[i]);
    return true;
  }
};

// The rest-pose prior: a bone's rotation from the canonical pose, r = weight * a. The
// silhouette and the flow hardly see a limb turning towards the camera; this keeps it
// where nothing in the footage moves it.
struct RotationRestCost {
  double weight = 1.0;
  template <typename T>
  bool operator()(const T* a, T* r) const {
    for (int i = 0; i < 3; ++i) r[i] = T(weight) * a[i];
    return true;
  }
};

inline ResidualBlock make_rotation_rest_residual(double* a, double weight) {
  ResidualBlock block;
  block.cost.reset(new ceres::AutoDiffCostFunction<RotationRestCost, 3, 3>(new RotationRestCost{weight}));
  block.parameters = {a};
  return block;
}

// The limb-plane prior: a limb bone's rotation out of the body's plane of symmetry (z = 0 in
// canonical space, ArticulatedModel::symmetric_bones' mirror), r = weight * (a_x, a_y):
// bending about z is free, abduction and twist are not.
struct RotationPlaneCost {
  double weight = 1.0;
  template <typename T>
  bool operator()(const T* a, T* r) const {
    r[0] = T(weight) * a[0];
    r[1] = T(weight) * a[1];
    return true;
  }
};

inline ResidualBlock make_rotation_plane_residual(double* a, double weight) {
  ResidualBlock block;
  block.cost.reset(new ceres::AutoDiffCostFunction<RotationPlaneCost, 2, 3>(new RotationPlaneCost{weight}));
  block.parameters = {a};
  return block;
}

enum class MotionBlock { kTranslation, kRotation };

// The residual on the blocks of consecutive frames: first order when c is null, second
// order otherwise. a, b, c: 3-vectors (FramePose::translation_block / rotation_block).
inline ResidualBlock make_motion_smoothness_residual(MotionBlock kind, double* a, double* b,
                                                     double* c, double weight) {
  ResidualBlock block;
  if (c == nullptr) {
    if (kind == MotionBlock::kTranslation)
      block.cost.reset(new ceres::AutoDiffCostFunction<TranslationVelocityCost, 3, 3, 3>(
          new TranslationVelocityCost{weight}));
    else
      block.cost.reset(new ceres::AutoDiffCostFunction<RotationVelocityCost, 3, 3, 3>(
          new RotationVelocityCost{weight}));
    block.parameters = {a, b};
  } else {
    if (kind == MotionBlock::kTranslation)
      block.cost.reset(new ceres::AutoDiffCostFunction<TranslationAccelerationCost, 3, 3, 3, 3>(
          new TranslationAccelerationCost{weight}));
    else
      block.cost.reset(new ceres::AutoDiffCostFunction<RotationAccelerationCost, 3, 3, 3, 3>(
          new RotationAccelerationCost{weight}));
    block.parameters = {a, b, c};
  }
  return block;
}

}  // namespace s3o
