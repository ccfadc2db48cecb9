#include "s3o/articulation/frame_kinematics.h"

#include <ceres/jet.h>
#include <ceres/rotation.h>

namespace s3o {

namespace {

// R(theta) and dR/dtheta_i, from the same ceres::AngleAxisToRotationMatrix the autodiff
// path uses, so that both agree to rounding.
void rotation_and_derivatives(const double* theta, Eigen::Matrix3d* R,
                              std::array<Eigen::Matrix3d, 3>* dR) {
  using J = ceres::Jet<double, 3>;
  const J aa[3] = {J(theta[0], 0), J(theta[1], 1), J(theta[2], 2)};
  J m[9];
  ceres::AngleAxisToRotationMatrix(aa, ceres::RowMajorAdapter3x3(m));
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      (*R)(r, c) = m[3 * r + c].a;
      for (int i = 0; i < 3; ++i) (*dR)[i](r, c) = m[3 * r + c].v[i];
    }
}

}  // namespace

void FrameKinematics::update(const Skeleton& skeleton, const double* translation,
                             const double* rotations) {
  const int B = skeleton.size();
  G.resize(B);
  S.resize(B);
  Eigen::Matrix3d R;
  std::array<Eigen::Matrix3d, 3> dR;
  for (int b = 0; b < B; ++b) {
    rotation_and_derivatives(rotations + 3 * b, &R, &dR);
    const int p = skeleton.bones[b].parent;
    Eigen::Matrix3d Rp = Eigen::Matrix3d::Identity();
    Eigen::Vector3d tp = Eigen::Vector3d::Zero();
    if (p >= 0) {
      Rp = G[p].leftCols<3>();
      tp = G[p].col(3);
    }
    // L = [R | l]: the root carries the translation, a child rotates about its head.
    Eigen::Vector3d l;
    const Eigen::Vector3d h = skeleton.bones[b].head;
    if (p >= 0)
      l = h - R * h;
    else
      l = Eigen::Map<const Eigen::Vector3d>(translation);
    G[b].leftCols<3>() = Rp * R;
    G[b].col(3) = Rp * l + tp;
    // G_b^-1 = [Rg^T | -Rg^T tg].
    const Eigen::Matrix3d RgT = G[b].leftCols<3>().transpose();
    const Eigen::Vector3d tg = G[b].col(3);
    for (int i = 0; i < 3; ++i) {
      // dL = [dR | dl], dl = -dR h for a child (the head stays put), 0 for the root.
      const Eigen::Vector3d dl = p >= 0 ? Eigen::Vector3d(-dR[i] * h) : Eigen::Vector3d::Zero();
      // A = G_parent dL = [Rp dR | Rp dl] (its bottom row is 0); S = A G_b^-1.
      const Eigen::Matrix3d A = Rp * dR[i];
      const Eigen::Vector3d a = Rp * dl;
      S[b][i].leftCols<3>() = A * RgT;
      S[b][i].col(3) = a - A * RgT * tg;
    }
  }
}

void pose_vertex(const VertexPosing& posing, const FrameKinematics& kinematics, const double* x,
                 double* X, double* dX_drotations, double* dX_dx) {
  const Eigen::Vector3d xc(x[0], x[1], x[2]);
  const std::vector<int>& bones = posing.bones();
  Eigen::Vector3d P[4];
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d dx = Eigen::Matrix3d::Zero();
  for (int k = 0; k < posing.skin_count(); ++k) {
    const Matrix34d& G = kinematics.G[bones[posing.skin_slot(k)]];
    P[k] = posing.skin_weight(k) * (G.leftCols<3>() * xc + G.col(3));
    sum += P[k];
    if (dX_dx) dx += posing.skin_weight(k) * G.leftCols<3>();
  }
  for (int i = 0; i < 3; ++i) X[i] = sum[i];
  using RowMatrix3d = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
  if (dX_dx) Eigen::Map<RowMatrix3d>{dX_dx} = dx;
  if (!dX_drotations) return;
  for (int m = 0; m < posing.num_bones(); ++m) {
    // The weighted, homogeneous sum of the skin entries this bone's rotation moves.
    Eigen::Vector3d Y = Eigen::Vector3d::Zero();
    double omega = 0;
    const unsigned mask = posing.subtree_mask(m);
    for (int k = 0; k < posing.skin_count(); ++k)
      if (mask & (1u << k)) {
        Y += P[k];
        omega += posing.skin_weight(k);
      }
    Eigen::Map<RowMatrix3d> J(dX_drotations + 9 * m);
    for (int i = 0; i < 3; ++i) {
      const Matrix34d& S = kinematics.S[bones[m]][i];
      J.col(i) = S.leftCols<3>() * Y + omega * S.col(3);
    }
  }
}

}  // namespace s3o
