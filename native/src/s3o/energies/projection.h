// The camera as the energies see it: one focal length f for the clip, a Ceres parameter
// block of size 1 (fx = f, fy = aspect * f), with the principal point and the pixel aspect
// held fixed. Residuals of points behind the camera cannot be evaluated: the functors
// return false there, so Ceres rejects a step that would carry a vertex behind the camera;
// the residual builders only take vertices that are in front at the start.
#pragma once

#include "s3o/render/camera.h"
#include "s3o/render/image_sampling.h"

namespace s3o {

struct FocalProjection {
  double aspect = 1.0;  // fy / fx
  double cx = 0, cy = 0;
  double near = kDefaultNear;

  static FocalProjection from_camera(const PinholeCamera& camera) {
    FocalProjection p;
    p.aspect = camera.fx > 0 ? camera.fy / camera.fx : 1.0;
    p.cx = camera.cx;
    p.cy = camera.cy;
    return p;
  }

  // uv of X (camera space) with focal length focal[0]; false when X is behind the camera.
  template <typename T>
  bool operator()(const T* focal, const T* X, T* uv) const {
    if (!(scalar_part(X[2]) > near)) return false;
    project_point(X, focal[0], focal[0] * T(aspect), T(cx), T(cy), uv);
    return true;
  }
};

}  // namespace s3o
