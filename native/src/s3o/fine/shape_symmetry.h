// Symmetry of the canonical shape for an articulated body (the paper's L_symm, extended to
// limbs that are not mirror images in the rest pose). The canonical frame is the rest
// pose, and a side view in mid-stride puts the left and the right leg of a pair at
// different angles, so mirroring the whole shape about z = 0 would pull a leg towards
// where its partner is not. Each bone gets a map onto its mirror partner instead:
// - a bone without a partner (trunk, head, tail) maps by the reflection phi(x, y, z) =
//   (x, y, -z);
// - bone a paired with bone b maps by reflecting, then rotating about b's head so that
//   a's mirrored direction becomes b's: x -> h_b + Q (M x - M h_a), M = diag(1, 1, -1),
//   Q the shortest rotation from M (t_a - h_a) to t_b - h_b.
// A vertex i dominated by bone a is matched to the vertex j dominated by a's partner
// nearest to map_a(X_i) (re-found between solves, ICP style), and, point-to-plane with
// n_j the vertex normal at j and t1, t2 completing it to a basis,
//   r = weight * (n_j . d, tangent_weight t1 . d, tangent_weight t2 . d),
//   d = X_j - map_a(X_i)      (3 residuals):
// vertex to vertex, the spacing of the vertices alone (half an edge) would pull the
// surface into folds; point to plane, the two sides slide along each other.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "s3o/articulation/skeleton.h"
#include "s3o/energies/residual_block.h"

namespace s3o {

// x -> A x + c.
struct AffineMap {
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  Eigen::Vector3d operator()(const Eigen::Vector3d& x) const { return A * x + c; }
};

// B maps (see the top) and the partner of every bone (itself when it has none).
std::vector<AffineMap> bone_symmetry_maps(const Skeleton& skeleton,
                                          const std::vector<std::array<int, 2>>& symmetric_bones,
                                          std::vector<int>* partner = nullptr);

struct ShapeSymmetryMatch {
  int vertex = -1;
  int mirror = -1;
  int bone = -1;  // the map used: the dominant bone of `vertex`
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit normal at `mirror`; 0: point to point
};

// Area-weighted vertex normals of (V, F), unit (0 for a vertex without area).
Eigen::MatrixXd vertex_normals(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

// For every stride-th vertex of the mesh (V: N x 3, F: M x 3), its match (see the top),
// each unordered pair once; matches farther than max_distance * the mesh's extent are
// left out. dominant: N entries, the dominant bone of each vertex.
std::vector<ShapeSymmetryMatch> shape_symmetry_correspondences(
    const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::vector<int>& dominant,
    const std::vector<AffineMap>& maps,
    const std::vector<int>& partner, double max_distance, int stride = 1, int offset = 0);

// The residual of one match on the row-major N x 3 canonical vertices.
ResidualBlock make_shape_symmetry_residual(const ShapeSymmetryMatch& match, const AffineMap& map,
                                           double* vertices, double weight, double tangent_weight = 0.1);

}  // namespace s3o
