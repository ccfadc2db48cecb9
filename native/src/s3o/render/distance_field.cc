#include "s3o/render/distance_field.h"

#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"

namespace s3o {

DistanceField::DistanceField(const cv::Mat& mask) {
  if (mask.empty() || mask.type() != CV_8UC1)
    throw InputError("a distance field needs a non-empty CV_8UC1 mask");
  const cv::Mat inside = mask != 0;
  if (cv::countNonZero(inside) == 0)
    throw InputError("the mask is empty: there is no subject to fit to");
  // Outside: distance from background pixel centres to the nearest mask pixel centre.
  cv::Mat dist_out;
  const cv::Mat outside = mask == 0;
  if (cv::countNonZero(outside) > 0)
    cv::distanceTransform(outside, dist_out, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  else
    dist_out = cv::Mat::zeros(mask.size(), CV_32FC1);
  // Inside: distance to the nearest background centre, the frame's border counting as one.
  cv::Mat padded, dist_in;
  cv::copyMakeBorder(inside, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::distanceTransform(padded, dist_in, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  dist_in = dist_in(cv::Rect(1, 1, mask.cols, mask.rows));
  // Edge pixels sit half a pixel from the edge on either side, so the bilinear patch
  // between them crosses zero on the edge itself.
  values_.create(mask.size(), CV_32FC1);
  for (int j = 0; j < mask.rows; ++j) {
    const uint8_t* m = inside.ptr<uint8_t>(j);
    const float* o = dist_out.ptr<float>(j);
    const float* in = dist_in.ptr<float>(j);
    float* out = values_.ptr<float>(j);
    for (int i = 0; i < mask.cols; ++i) out[i] = m[i] ? -(in[i] - 0.5f) : o[i] - 0.5f;
  }
}

Eigen::Vector2d DistanceField::gradient(double u, double v) const {
  using J = ceres::Jet<double, 2>;
  const J s = (*this)(J(u, 0), J(v, 1));
  return Eigen::Vector2d(s.v[0], s.v[1]);
}

}  // namespace s3o
