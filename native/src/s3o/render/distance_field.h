// The signed distance to a mask's edge, in pixels, for the silhouette energies: positive
// outside the mask, negative inside, zero on the edge between a mask pixel and a
// background pixel. Built from cv::distanceTransform (exact Euclidean) of the mask's
// complement and of the mask; sampled bilinearly between pixel centres, so the field is
// continuous and its gradient (the patch's slope) points away from the mask.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <ceres/jet.h>
#include <opencv2/core.hpp>

#include "s3o/render/image_sampling.h"

namespace s3o {

class DistanceField {
 public:
  DistanceField() = default;
  // mask: CV_8UC1, nonzero = inside. Throws InputError for an empty image or a mask
  // with no foreground. The frame's border counts as background for the inside distance.
  explicit DistanceField(const cv::Mat& mask);

  int width() const { return values_.cols; }
  int height() const { return values_.rows; }
  // CV_32FC1: the signed distance at each pixel centre.
  const cv::Mat& values() const { return values_; }

  // The field at the continuous pixel position (u, v) (corner convention). Beyond the
  // image, a point outside the mask adds its distance to the image (the pull still points
  // back in); where the mask touches the border the subject may continue beyond the
  // frame, so such points keep the border's (negative) value. T: double or ceres::Jet.
  template <typename T>
  T operator()(const T& u, const T& v) const {
    const double us = scalar_part(u), vs = scalar_part(v);
    const double W = values_.cols, H = values_.rows;
    T uc = u, vc = v;
    bool beyond = false;
    if (!(us >= 0.5)) uc = T(0.5), beyond = true;
    if (!(us <= W - 0.5)) uc = T(W - 0.5), beyond = true;
    if (!(vs >= 0.5)) vc = T(0.5), beyond = true;
    if (!(vs <= H - 0.5)) vc = T(H - 0.5), beyond = true;
    T s;
    sample_bilinear<1>(values_, uc, vc, &s);
    if (beyond && scalar_part(s) > 0) {
      const T du = u - uc, dv = v - vc;
      const double d2 = scalar_part(du * du + dv * dv);
      if (d2 > 0) s += sqrt(du * du + dv * dv);  // d2 > 0: the sqrt's derivative is finite
    }
    return s;
  }

  double value(double u, double v) const { return (*this)(u, v); }
  // d(field)/d(u, v) at (u, v).
  Eigen::Vector2d gradient(double u, double v) const;

 private:
  cv::Mat values_;
};

}  // namespace s3o
