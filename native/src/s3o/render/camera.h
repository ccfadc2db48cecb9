// The pinhole camera at the working resolution, in the bundle's convention: camera space
// is OpenCV's (x right, y down, looking down +z) and a point X projects to
//   u = fx X/Z + cx,   v = fy Y/Z + cy,
// in continuous pixels with (0, 0) the top-left corner of the image, so the centre of
// pixel (i, j) is at (i + 0.5, j + 0.5) and the point lies in pixel (floor u, floor v).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace s3o {

// Points with Z at or below this (camera units) are behind the camera for projection.
constexpr double kDefaultNear = 1e-6;

struct PinholeCamera {
  double fx = 0, fy = 0;  // focal lengths, working pixels
  double cx = 0, cy = 0;  // principal point, working pixels (corner convention)
  int width = 0, height = 0;  // working resolution

  // Square pixels, principal point at the image centre (width / 2, height / 2).
  static PinholeCamera from_focal(double focal, int width, int height);
  Eigen::Matrix3d K() const;
  // The same camera for images `scale` times as large (working = original * scale, so
  // scaled(1 / scale) gives the bundle's intrinsics in original pixels).
  PinholeCamera scaled(double scale) const;
  // Throws InputError unless focal lengths are positive, everything finite, size >= 1.
  void Check() const;
};

// Projection for Ceres functors (double or Jet); no guard: the caller ensures X[2] > 0.
template <typename T>
void project_point(const T* X, const T& fx, const T& fy, const T& cx, const T& cy, T* uv) {
  uv[0] = fx * X[0] / X[2] + cx;
  uv[1] = fy * X[1] / X[2] + cy;
}

// Projects X; false (and uv untouched) when X is behind the camera (Z <= near) or not finite.
bool project(const PinholeCamera& camera, const Eigen::Vector3d& X, Eigen::Vector2d* uv,
             double near = kDefaultNear);

// Projections of V (N x 3, camera space): N x 2. Rows of vertices behind the camera (or
// not finite) are set to (-1, -1), outside every image, and marked 0 in `in_front`
// (N entries, 1 = projected) when it is given. Never NaN.
Eigen::MatrixXd project_vertices(const PinholeCamera& camera, const Eigen::MatrixXd& V,
                                 std::vector<uint8_t>* in_front = nullptr,
                                 double near = kDefaultNear);

// The 3 x 3 intrinsics of the bundle (original pixels) for a working camera, where
// working = original * scale (Footage::scale).
Eigen::Matrix3f bundle_intrinsics(const PinholeCamera& working_camera, double scale);

}  // namespace s3o
