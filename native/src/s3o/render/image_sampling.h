// Bilinear sampling of float images at continuous pixel positions, for Ceres functors.
//
// Positions follow the bundle's convention: pixel (i, j)'s value sits at its centre
// (i + 0.5, j + 0.5). Between centres the image is the bilinear patch; beyond the outer
// centres it takes the border value. T may be double or a ceres::Jet: the position's
// derivative flows through the patch, so d(value)/d(u, v) is the patch's slope (the
// discrete gradient), which is what a Gauss-Newton step wants.
#pragma once

#include <cmath>

#include <ceres/jet.h>
#include <opencv2/core.hpp>

namespace s3o {

// The value part of a scalar used in an autodiff functor.
inline double scalar_part(double x) { return x; }
template <typename T, int N>
double scalar_part(const ceres::Jet<T, N>& x) {
  return scalar_part(x.a);
}

// out[c] for the C channels of `image` (CV_32FC(C), non-empty) at (u, v).
template <int C, typename T>
void sample_bilinear(const cv::Mat& image, const T& u, const T& v, T* out) {
  const int W = image.cols, H = image.rows;
  // Grid coordinates: pixel centres at integers.
  T x = u - 0.5, y = v - 0.5;
  const double xs = scalar_part(x), ys = scalar_part(y);
  // Clamp on the value so that the derivative beyond the border is 0 (constant border).
  if (!(xs > 0)) x = T(0);
  if (!(xs < W - 1)) x = T(W - 1);
  if (!(ys > 0)) y = T(0);
  if (!(ys < H - 1)) y = T(H - 1);
  const double xc = scalar_part(x), yc = scalar_part(y);
  int i0 = static_cast<int>(std::floor(xc)), j0 = static_cast<int>(std::floor(yc));
  i0 = i0 < 0 ? 0 : (i0 > W - 2 ? (W >= 2 ? W - 2 : 0) : i0);
  j0 = j0 < 0 ? 0 : (j0 > H - 2 ? (H >= 2 ? H - 2 : 0) : j0);
  const int i1 = W >= 2 ? i0 + 1 : i0, j1 = H >= 2 ? j0 + 1 : j0;
  const T ax = x - T(i0), ay = y - T(j0);
  const float* r0 = image.ptr<float>(j0);
  const float* r1 = image.ptr<float>(j1);
  for (int c = 0; c < C; ++c) {
    const T top = T(double(r0[C * i0 + c])) * (T(1) - ax) + T(double(r0[C * i1 + c])) * ax;
    const T bottom = T(double(r1[C * i0 + c])) * (T(1) - ax) + T(double(r1[C * i1 + c])) * ax;
    out[c] = top * (T(1) - ay) + bottom * ay;
  }
}

}  // namespace s3o
