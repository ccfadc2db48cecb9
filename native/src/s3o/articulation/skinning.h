// Skinning weights from Gaussian bones (paper 3.3 "Skinning Weights", after LASR): each
// bone b is an ellipsoid with centre C_b and precision Q_b = V_b^T Lambda_b V_b, and
//   W[n, b] = F exp(-0.5 (X_n - C_b)^T Q_b (X_n - C_b)),
// normalised over the bones. We keep the top 4 bones per vertex and renormalise, so that a
// Blender armature (vertex groups) and glTF (4 joints per vertex) carry W exactly.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "s3o/articulation/skeleton.h"

namespace s3o {

// B Gaussian ellipsoids.
struct GaussianBones {
  Eigen::MatrixXd centers;                   // B x 3, C_b in canonical space
  std::vector<Eigen::Matrix3d> orientations;  // B, V_b: rows are the ellipsoid's axes (orthonormal)
  Eigen::MatrixXd scales;                    // B x 3, diagonal of Lambda_b (1 / sigma^2 per axis), > 0

  int size() const { return static_cast<int>(centers.rows()); }
  // Q_b = V_b^T Lambda_b V_b.
  Eigen::Matrix3d precision(int b) const;
  // Throws Error unless the shapes agree and every scale is positive and finite.
  void Check() const;
};

struct SkinningOptions {
  // sigma along the bone = length_scale * length / 2 (so neighbouring bones of a chain
  // weigh the same at their joint).
  double length_scale = 1.0;
  // sigma across the bone = radius_scale * radius (the body's surface sits at one sigma).
  double radius_scale = 1.0;
  // Floor of every sigma as a fraction of the skeleton's extent (bounding-box diagonal of
  // heads and tails), for zero-length bones and bones without a radius.
  double min_sigma = 0.01;
  // Bones kept per vertex (the rest are set to 0 and the row renormalised); 1 to 4.
  int max_influences = 4;

  void Check() const;  // throws InputError naming the setting
};

// The Gaussian bones of a skeleton: centre at the bone's middle, first axis along the
// bone, sigmas from its length and radius (options). Throws Error for an invalid skeleton.
GaussianBones gaussian_bones_from_skeleton(const Skeleton& skeleton,
                                           const SkinningOptions& options = {});

// Log of the unnormalised density, -0.5 (x - C)^T Q (x - C), for one bone; templated so
// that Ceres autodiff can differentiate it (x, center: 3; precision: 3 x 3 row-major).
template <typename T, typename S>
T gaussian_bone_log_density(const T* x, const S* center, const S* precision) {
  T d[3] = {x[0] - T(center[0]), x[1] - T(center[1]), x[2] - T(center[2])};
  T q = T(0);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) q += d[i] * T(precision[3 * i + j]) * d[j];
  return T(-0.5) * q;
}

// Skinning weights of the vertices V (N x 3) under the bones: W (N x B), rows >= 0 summing
// to 1, at most options.max_influences nonzeros per row. Computed in log space
// (log-sum-exp), so a vertex far from every bone still gets finite weights (its nearest
// bone in the Mahalanobis sense). Ties go to the lower bone index (deterministic).
// Throws InputError for non-finite vertices.
Eigen::MatrixXd skinning_weights(const Eigen::MatrixXd& V, const GaussianBones& bones,
                                 const SkinningOptions& options = {});

// The Gaussian bones carried along when the vertices they skin move from V_before to
// V_after (both N x 3; W: N x B, the weights at V_before): each centre moves by the mean
// displacement of the vertices it dominates in W, so that skinning_weights(V_after,
// result) gives a limb that moved off its bone back to that bone (the bone's own Gaussian
// would hand it to the body). Orientations and scales are kept; a bone that dominates no
// vertex keeps its centre. Throws InputError when the shapes do not agree.
GaussianBones carry_gaussian_bones(const GaussianBones& bones, const Eigen::MatrixXd& V_before,
                                   const Eigen::MatrixXd& V_after, const Eigen::MatrixXd& W);

// The nonzeros of W per vertex, for the posing of one vertex in a cost functor.
struct SkinRow {
  int count = 0;                        // number of bones used, 0..4
  std::array<int, 4> bone = {-1, -1, -1, -1};
  std::array<double, 4> weight = {0, 0, 0, 0};
};

// Rows of W (N x B) as SkinRows, bones by decreasing weight; entries <= `threshold` are
// dropped and each row renormalised. Throws InputError when a row has more than 4
// nonzeros or none.
std::vector<SkinRow> sparse_skin(const Eigen::MatrixXd& W, double threshold = 0.0);

// The bone with the largest weight of each vertex (N), ties to the lower index.
std::vector<int> dominant_bones(const Eigen::MatrixXd& W);

}  // namespace s3o
