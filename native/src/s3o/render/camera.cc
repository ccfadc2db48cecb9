#include "s3o/render/camera.h"

#include <cmath>

#include "s3o/core/error.h"

namespace s3o {

PinholeCamera PinholeCamera::from_focal(double focal, int width, int height) {
  PinholeCamera c;
  c.fx = c.fy = focal;
  c.cx = 0.5 * width;
  c.cy = 0.5 * height;
  c.width = width;
  c.height = height;
  return c;
}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

PinholeCamera PinholeCamera::scaled(double scale) const {
  require(scale > 0 && std::isfinite(scale), "the camera's scale must be positive");
  PinholeCamera c = *this;
  // The corner convention makes this a pure scale: no half-pixel shift.
  c.fx *= scale;
  c.fy *= scale;
  c.cx *= scale;
  c.cy *= scale;
  c.width = static_cast<int>(std::lround(width * scale));
  c.height = static_cast<int>(std::lround(height * scale));
  return c;
}

void PinholeCamera::Check() const {
  require(std::isfinite(fx) && std::isfinite(fy) && fx > 0 && fy > 0,
          "the camera's focal length must be positive");
  require(std::isfinite(cx) && std::isfinite(cy), "the camera's principal point must be finite");
  require(width >= 1 && height >= 1, "the camera's image size must be at least 1 x 1 pixels");
}

bool project(const PinholeCamera& camera, const Eigen::Vector3d& X, Eigen::Vector2d* uv,
             double near) {
  if (!X.allFinite() || !(X.z() > near)) return false;
  uv->x() = camera.fx * X.x() / X.z() + camera.cx;
  uv->y() = camera.fy * X.y() / X.z() + camera.cy;
  return true;
}

Eigen::MatrixXd project_vertices(const PinholeCamera& camera, const Eigen::MatrixXd& V,
                                 std::vector<uint8_t>* in_front, double near) {
  if (V.rows() > 0 && V.cols() != 3) throw InputError("vertices must be an N x 3 matrix");
  const int N = static_cast<int>(V.rows());
  Eigen::MatrixXd uv(N, 2);
  if (in_front) in_front->assign(N, 0);
  for (int n = 0; n < N; ++n) {
    Eigen::Vector2d p;
    if (project(camera, V.row(n).transpose(), &p, near)) {
      uv.row(n) = p.transpose();
      if (in_front) (*in_front)[n] = 1;
    } else {
      uv.row(n) << -1, -1;
    }
  }
  return uv;
}

Eigen::Matrix3f bundle_intrinsics(const PinholeCamera& working_camera, double scale) {
  require(scale > 0 && std::isfinite(scale), "the footage scale must be positive");
  return working_camera.scaled(1.0 / scale).K().cast<float>();
}

}  // namespace s3o
