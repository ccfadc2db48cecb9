#include "s3o/fine/shape_symmetry.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>

#include <ceres/sized_cost_function.h>
#include <Eigen/Geometry>

#include "s3o/core/error.h"
#include "s3o/energies/nearest.h"
#include "s3o/energies/subsample.h"

namespace s3o {

namespace {

// r = P (x_j - A x_i - c), P = weight * [n; tw t1; tw t2] (3 x 3, rows); parameters x_i, x_j.
class MapCost final : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  MapCost(const AffineMap& map, const Eigen::Matrix3d& P) : map_(map), P_(P) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    const Eigen::Map<const Eigen::Vector3d> xi(p[0]), xj(p[1]);
    Eigen::Map<Eigen::Vector3d> res(r);
    res = P_ * (xj - map_.A * xi - map_.c);
    using Row3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
    if (J && J[0]) Eigen::Map<Row3>{J[0]} = -P_ * map_.A;
    if (J && J[1]) Eigen::Map<Row3>{J[1]} = P_;
    return true;
  }

 private:
  AffineMap map_;
  Eigen::Matrix3d P_;
};

// A vertex that is its own mirror: r = P (x - A x - c).
class SelfMapCost final : public ceres::SizedCostFunction<3, 3> {
 public:
  SelfMapCost(const AffineMap& map, const Eigen::Matrix3d& P) : map_(map), P_(P) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    const Eigen::Map<const Eigen::Vector3d> x(p[0]);
    Eigen::Map<Eigen::Vector3d> res(r);
    res = P_ * (x - map_.A * x - map_.c);
    using Row3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
    if (J && J[0]) Eigen::Map<Row3>{J[0]} = P_ * (Eigen::Matrix3d::Identity() - map_.A);
    return true;
  }

 private:
  AffineMap map_;
  Eigen::Matrix3d P_;
};

Eigen::Matrix3d projector(const Eigen::Vector3d& n, double weight, double tangent_weight) {
  if (n.squaredNorm() < 0.5) return weight * Eigen::Matrix3d::Identity();
  int least = 0;
  n.cwiseAbs().minCoeff(&least);
  const Eigen::Vector3d t1 = n.cross(Eigen::Vector3d::Unit(least)).normalized();
  const Eigen::Vector3d t2 = n.cross(t1);
  Eigen::Matrix3d P;
  P.row(0) = weight * n.transpose();
  P.row(1) = weight * tangent_weight * t1.transpose();
  P.row(2) = weight * tangent_weight * t2.transpose();
  return P;
}

}  // namespace

std::vector<AffineMap> bone_symmetry_maps(const Skeleton& skeleton,
                                          const std::vector<std::array<int, 2>>& symmetric_bones,
                                          std::vector<int>* partner_out) {
  const int B = skeleton.size();
  const Eigen::Matrix3d M = Eigen::Vector3d(1, 1, -1).asDiagonal();
  std::vector<int> partner(B);
  std::iota(partner.begin(), partner.end(), 0);
  for (const auto& pr : symmetric_bones)
    if (pr[0] >= 0 && pr[0] < B && pr[1] >= 0 && pr[1] < B && pr[0] != pr[1]) {
      partner[pr[0]] = pr[1];
      partner[pr[1]] = pr[0];
    }
  std::vector<AffineMap> maps(B);
  for (int a = 0; a < B; ++a) {
    const int b = partner[a];
    maps[a].A = M;
    maps[a].c.setZero();
    if (b == a) continue;
    const Bone &A = skeleton.bones[a], &Bb = skeleton.bones[b];
    const Eigen::Vector3d da = M * (A.tail - A.head), db = Bb.tail - Bb.head;
    Eigen::Matrix3d Q = Eigen::Matrix3d::Identity();
    if (da.norm() > 1e-12 && db.norm() > 1e-12)
      Q = Eigen::Quaterniond::FromTwoVectors(da, db).toRotationMatrix();
    maps[a].A = Q * M;
    maps[a].c = Bb.head - Q * M * A.head;
  }
  if (partner_out) *partner_out = partner;
  return maps;
}

Eigen::MatrixXd vertex_normals(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  Eigen::MatrixXd Nn = Eigen::MatrixXd::Zero(V.rows(), 3);
  for (int f = 0; f < F.rows(); ++f) {
    const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
    if (a < 0 || b < 0 || c < 0 || a >= V.rows() || b >= V.rows() || c >= V.rows()) continue;
    const Eigen::Vector3d e1 = (V.row(b) - V.row(a)).transpose(), e2 = (V.row(c) - V.row(a)).transpose();
    const Eigen::Vector3d n = e1.cross(e2);
    for (int v : {a, b, c}) Nn.row(v) += n.transpose();  // |n| = twice the area
  }
  for (int v = 0; v < Nn.rows(); ++v) {
    const double l = Nn.row(v).norm();
    Nn.row(v) = l > 1e-300 ? Eigen::RowVector3d(Nn.row(v) / l) : Eigen::RowVector3d::Zero();
  }
  return Nn;
}

std::vector<ShapeSymmetryMatch> shape_symmetry_correspondences(
    const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::vector<int>& dominant,
    const std::vector<AffineMap>& maps,
    const std::vector<int>& partner, double max_distance, int stride, int offset) {
  const int N = static_cast<int>(V.rows());
  const int B = static_cast<int>(maps.size());
  std::vector<ShapeSymmetryMatch> out;
  if (N == 0) return out;
  if (static_cast<int>(dominant.size()) != N || static_cast<int>(partner.size()) != B)
    throw InputError("the symmetry needs the dominant bone of every vertex and a partner of every bone");
  const double extent = N >= 2 ? (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm() : 0.0;
  const double max2 = std::pow(max_distance * extent, 2);
  // The vertices of each bone, and their k-d trees' inputs.
  std::vector<std::vector<int>> of_bone(B);
  for (int n = 0; n < N; ++n)
    if (dominant[n] >= 0 && dominant[n] < B) of_bone[dominant[n]].push_back(n);
  const Eigen::MatrixXd normals = vertex_normals(V, F);
  std::set<std::pair<int, int>> seen;
  for (int a = 0; a < B; ++a) {
    const int b = partner[a];
    if (of_bone[a].empty() || of_bone[b].empty()) continue;
    std::vector<int> queries_of;
    for (size_t k = 0; k < of_bone[a].size(); ++k)
      if (keep_kth(of_bone[a][k], stride, offset)) queries_of.push_back(of_bone[a][k]);
    if (queries_of.empty()) continue;
    Eigen::MatrixXd points(of_bone[b].size(), 3), queries(queries_of.size(), 3);
    for (size_t k = 0; k < of_bone[b].size(); ++k) points.row(k) = V.row(of_bone[b][k]);
    for (size_t k = 0; k < queries_of.size(); ++k)
      queries.row(k) = maps[a](V.row(queries_of[k]).transpose()).transpose();
    std::vector<double> d2;
    const std::vector<int> nearest = nearest_neighbors(points, queries, &d2);
    for (size_t k = 0; k < queries_of.size(); ++k) {
      if (nearest[k] < 0 || d2[k] > max2) continue;
      const int i = queries_of[k], j = of_bone[b][nearest[k]];
      if (i != j && !seen.insert({std::min(i, j), std::max(i, j)}).second) continue;
      out.push_back({i, j, a, normals.row(j).transpose()});
    }
  }
  return out;
}

ResidualBlock make_shape_symmetry_residual(const ShapeSymmetryMatch& match, const AffineMap& map,
                                           double* vertices, double weight, double tangent_weight) {
  if (match.vertex < 0 || match.mirror < 0) throw InputError("a symmetry match refers to no vertex");
  const Eigen::Matrix3d P = projector(match.normal, weight, tangent_weight);
  ResidualBlock block;
  if (match.vertex == match.mirror) {
    block.cost = std::make_unique<SelfMapCost>(map, P);
    block.parameters = {vertices + 3 * match.vertex};
  } else {
    block.cost = std::make_unique<MapCost>(map, P);
    block.parameters = {vertices + 3 * match.vertex, vertices + 3 * match.mirror};
  }
  return block;
}

}  // namespace s3o
