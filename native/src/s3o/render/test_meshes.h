// Meshes with known answers for the unit tests only (header-only, never in the library).
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace s3o::testing {

// A UV sphere of radius r around c: `rings` latitude bands, `segments` longitudes;
// triangles counter-clockwise seen from outside.
inline void uv_sphere(int rings, int segments, double r, const Eigen::Vector3d& c,
                      Eigen::MatrixXd* V, Eigen::MatrixXi* F) {
  const int N = 2 + (rings - 1) * segments;
  V->resize(N, 3);
  V->row(0) = (c + Eigen::Vector3d(0, 0, r)).transpose();
  V->row(N - 1) = (c - Eigen::Vector3d(0, 0, r)).transpose();
  for (int i = 1; i < rings; ++i) {
    const double th = M_PI * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double ph = 2 * M_PI * j / segments;
      V->row(1 + (i - 1) * segments + j) =
          (c + r * Eigen::Vector3d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph),
                                   std::cos(th)))
              .transpose();
    }
  }
  auto at = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  F->resize(2 * segments * (rings - 1), 3);
  int f = 0;
  for (int j = 0; j < segments; ++j) F->row(f++) << 0, at(1, j), at(1, j + 1);
  for (int i = 1; i < rings - 1; ++i)
    for (int j = 0; j < segments; ++j) {
      F->row(f++) << at(i, j), at(i + 1, j), at(i + 1, j + 1);
      F->row(f++) << at(i, j), at(i + 1, j + 1), at(i, j + 1);
    }
  for (int j = 0; j < segments; ++j) F->row(f++) << N - 1, at(rings - 1, j + 1), at(rings - 1, j);
}

// An axis-aligned cube of side s centred at c, 12 triangles counter-clockwise from outside.
inline void cube(double s, const Eigen::Vector3d& c, Eigen::MatrixXd* V, Eigen::MatrixXi* F) {
  V->resize(8, 3);
  for (int k = 0; k < 8; ++k)
    V->row(k) = (c + 0.5 * s * Eigen::Vector3d(k & 1 ? 1 : -1, k & 2 ? 1 : -1, k & 4 ? 1 : -1))
                    .transpose();
  F->resize(12, 3);
  *F << 0, 2, 3, 0, 3, 1,   // z-
      4, 5, 7, 4, 7, 6,     // z+
      0, 1, 5, 0, 5, 4,     // y-
      2, 6, 7, 2, 7, 3,     // y+
      0, 4, 6, 0, 6, 2,     // x-
      1, 3, 7, 1, 7, 5;     // x+
}

// Six times the signed volume (positive when faces are counter-clockwise from outside).
inline double signed_volume6(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  double v = 0;
  for (int f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    v += a.dot(b.cross(c));
  }
  return v;
}

}  // namespace s3o::testing
