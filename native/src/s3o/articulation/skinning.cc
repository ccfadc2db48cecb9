#include "s3o/articulation/skinning.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include <Eigen/Geometry>

#include "s3o/core/error.h"

namespace s3o {

Eigen::Matrix3d GaussianBones::precision(int b) const {
  const Eigen::Matrix3d& V = orientations[b];
  return V.transpose() * scales.row(b).transpose().asDiagonal() * V;
}

void GaussianBones::Check() const {
  const int B = size();
  if (B == 0) throw Error("there are no Gaussian bones");
  if (centers.cols() != 3 || scales.rows() != B || scales.cols() != 3 ||
      static_cast<int>(orientations.size()) != B)
    throw Error("the Gaussian bones' centres, orientations and scales do not agree in number");
  for (int b = 0; b < B; ++b) {
    if (!centers.row(b).allFinite() || !orientations[b].allFinite())
      throw Error("Gaussian bone " + std::to_string(b) + " has non-finite coordinates");
    for (int k = 0; k < 3; ++k)
      if (!(scales(b, k) > 0) || !std::isfinite(scales(b, k)))
        throw Error("Gaussian bone " + std::to_string(b) + " has a scale that is not positive");
  }
}

void SkinningOptions::Check() const {
  require(length_scale > 0 && std::isfinite(length_scale),
          "skinning length_scale must be positive");
  require(radius_scale > 0 && std::isfinite(radius_scale),
          "skinning radius_scale must be positive");
  require(min_sigma > 0 && std::isfinite(min_sigma), "skinning min_sigma must be positive");
  require(max_influences >= 1 && max_influences <= 4,
          "skinning max_influences must be between 1 and 4");
}

namespace {

// Two unit vectors completing `u` to a right-handed orthonormal basis.
void complete_basis(const Eigen::Vector3d& u, Eigen::Vector3d* v, Eigen::Vector3d* w) {
  // The axis least aligned with u gives a well-conditioned cross product.
  int least = 0;
  u.cwiseAbs().minCoeff(&least);
  const Eigen::Vector3d a = Eigen::Vector3d::Unit(least);
  *v = u.cross(a).normalized();
  *w = u.cross(*v);
}

}  // namespace

GaussianBones gaussian_bones_from_skeleton(const Skeleton& skeleton,
                                           const SkinningOptions& options) {
  options.Check();
  skeleton.Check();
  const int B = skeleton.size();
  Eigen::Vector3d lo = skeleton.bones[0].head, hi = lo;
  for (const Bone& bone : skeleton.bones) {
    lo = lo.cwiseMin(bone.head).cwiseMin(bone.tail);
    hi = hi.cwiseMax(bone.head).cwiseMax(bone.tail);
  }
  double extent = (hi - lo).norm();
  if (!(extent > 0)) {
    // A single point-like skeleton: fall back to the largest radius for a scale.
    for (const Bone& bone : skeleton.bones) extent = std::max(extent, 2 * bone.radius);
  }
  if (!(extent > 0)) throw Error("the skeleton has no extent: all its joints coincide");
  const double floor_sigma = options.min_sigma * extent;

  GaussianBones g;
  g.centers.resize(B, 3);
  g.scales.resize(B, 3);
  g.orientations.resize(B);
  for (int b = 0; b < B; ++b) {
    const Bone& bone = skeleton.bones[b];
    const Eigen::Vector3d axis = bone.tail - bone.head;
    const double length = axis.norm();
    Eigen::Vector3d u = length > 1e-12 * extent ? Eigen::Vector3d(axis / length)
                                                 : Eigen::Vector3d::UnitY();
    Eigen::Vector3d v, w;
    complete_basis(u, &v, &w);
    g.orientations[b].row(0) = u;
    g.orientations[b].row(1) = v;
    g.orientations[b].row(2) = w;
    g.centers.row(b) = 0.5 * (bone.head + bone.tail);
    const double s_along = std::max(options.length_scale * 0.5 * length, floor_sigma);
    const double s_across = std::max(options.radius_scale * bone.radius, floor_sigma);
    g.scales.row(b) << 1 / (s_along * s_along), 1 / (s_across * s_across),
        1 / (s_across * s_across);
  }
  return g;
}

Eigen::MatrixXd skinning_weights(const Eigen::MatrixXd& V, const GaussianBones& bones,
                                 const SkinningOptions& options) {
  options.Check();
  bones.Check();
  if (V.rows() > 0 && V.cols() != 3) throw InputError("vertices must be an N x 3 matrix");
  if (!V.allFinite()) throw InputError("the mesh has vertices with non-finite coordinates");
  const int N = static_cast<int>(V.rows());
  const int B = bones.size();
  const int K = std::min(options.max_influences, B);
  std::vector<Eigen::Matrix3d> Q(B);
  for (int b = 0; b < B; ++b) Q[b] = bones.precision(b);

  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(N, B);
  std::vector<double> logw(B);
  std::vector<int> order(B);
  for (int n = 0; n < N; ++n) {
    const Eigen::Vector3d x = V.row(n).transpose();
    for (int b = 0; b < B; ++b) {
      const Eigen::Vector3d d = x - bones.centers.row(b).transpose();
      logw[b] = -0.5 * d.dot(Q[b] * d);
    }
    std::iota(order.begin(), order.end(), 0);
    std::partial_sort(order.begin(), order.begin() + K, order.end(), [&](int a, int b) {
      return logw[a] > logw[b] || (logw[a] == logw[b] && a < b);
    });
    // log-sum-exp over the kept bones: the largest term is exp(0) = 1, so the sum is in
    // [1, K] and the division is safe however far the vertex is.
    const double top = logw[order[0]];
    double sum = 0;
    for (int k = 0; k < K; ++k) sum += std::exp(logw[order[k]] - top);
    for (int k = 0; k < K; ++k) W(n, order[k]) = std::exp(logw[order[k]] - top) / sum;
  }
  return W;
}

GaussianBones carry_gaussian_bones(const GaussianBones& bones, const Eigen::MatrixXd& V_before,
                                   const Eigen::MatrixXd& V_after, const Eigen::MatrixXd& W) {
  bones.Check();
  const int B = bones.size();
  if (V_before.cols() != 3 || V_after.rows() != V_before.rows() || V_after.cols() != 3)
    throw InputError("the vertices before and after the move must be two N x 3 matrices");
  if (W.rows() != V_before.rows() || W.cols() != B)
    throw InputError("the skin weights must have one row per vertex and one column per bone");
  const Eigen::MatrixXd D = V_after - V_before;
  if (!D.allFinite()) throw InputError("the mesh has vertices with non-finite coordinates");
  // Each bone follows the vertices it dominates: a soft mean would also count the body's
  // vertices near a joint, which hold a little of a limb's weight but did not move with it.
  const std::vector<int> dominant = dominant_bones(W);
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(B, 3);
  std::vector<int> count(B, 0);
  for (int n = 0; n < static_cast<int>(dominant.size()); ++n) {
    sum.row(dominant[n]) += D.row(n);
    ++count[dominant[n]];
  }
  GaussianBones out = bones;
  for (int b = 0; b < B; ++b)
    if (count[b] > 0) out.centers.row(b) += sum.row(b) / count[b];
  return out;
}

std::vector<SkinRow> sparse_skin(const Eigen::MatrixXd& W, double threshold) {
  const int N = static_cast<int>(W.rows());
  std::vector<SkinRow> rows(N);
  for (int n = 0; n < N; ++n) {
    SkinRow& row = rows[n];
    std::vector<std::pair<double, int>> nz;
    for (int b = 0; b < W.cols(); ++b) {
      const double w = W(n, b);
      if (!std::isfinite(w) || w < 0)
        throw InputError("skin weights must be finite and non-negative (vertex " +
                         std::to_string(n) + ")");
      if (w > threshold) nz.emplace_back(-w, b);
    }
    if (nz.empty())
      throw InputError("vertex " + std::to_string(n) + " has no skin weight above the threshold");
    if (nz.size() > 4)
      throw InputError("vertex " + std::to_string(n) +
                       " has more than 4 bones with weight; keep the top 4 (max_influences)");
    std::sort(nz.begin(), nz.end());
    double sum = 0;
    for (const auto& e : nz) sum -= e.first;
    row.count = static_cast<int>(nz.size());
    for (int k = 0; k < row.count; ++k) {
      row.bone[k] = nz[k].second;
      row.weight[k] = -nz[k].first / sum;  // sum > threshold >= 0
    }
  }
  return rows;
}

std::vector<int> dominant_bones(const Eigen::MatrixXd& W) {
  std::vector<int> out(W.rows(), 0);
  for (int n = 0; n < W.rows(); ++n) {
    int best = 0;
    for (int b = 1; b < W.cols(); ++b)
      if (W(n, b) > W(n, best)) best = b;
    out[n] = best;
  }
  return out;
}

}  // namespace s3o
