#include "s3o/energies/texture.h"

#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"

namespace s3o {

cv::Mat texture_image(const cv::Mat& bgr, double blur) {
  if (bgr.empty() || bgr.type() != CV_8UC3) throw InputError("a texture image is made from an 8-bit colour frame");
  if (!(blur >= 0)) throw InputError("the texture's blur must be non-negative");
  cv::Mat f, lab;
  bgr.convertTo(f, CV_32FC3, 1.0 / 255.0);
  cv::cvtColor(f, lab, cv::COLOR_BGR2Lab);  // float input: L in [0, 100], a, b about [-127, 127]
  cv::multiply(lab, cv::Scalar(1.0 / 200.0, 1.0 / 100.0, 1.0 / 100.0), lab);
  if (blur > 0) cv::GaussianBlur(lab, lab, cv::Size(0, 0), blur);
  return lab;
}

}  // namespace s3o
