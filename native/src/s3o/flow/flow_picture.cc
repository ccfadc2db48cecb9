#include <cmath>

#include <opencv2/imgproc.hpp>

#include "s3o/flow/flow.h"

namespace s3o {

cv::Mat flow_to_color(const cv::Mat& flow, const cv::Mat& valid, double max_speed) {
  CV_Assert(flow.type() == CV_32FC2);
  std::vector<cv::Mat> xy;
  cv::split(flow, xy);
  cv::Mat magnitude, angle;
  cv::cartToPolar(xy[0], xy[1], magnitude, angle, true);
  if (max_speed <= 0) cv::minMaxLoc(magnitude, nullptr, &max_speed);
  if (!(max_speed > 1e-6)) max_speed = 1;
  cv::Mat hsv(flow.size(), CV_8UC3);
  for (int y = 0; y < flow.rows; ++y) {
    for (int x = 0; x < flow.cols; ++x) {
      const float a = angle.at<float>(y, x), m = magnitude.at<float>(y, x);
      const bool ok = valid.empty() || valid.at<uchar>(y, x) != 0;
      hsv.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(a / 2),
                                          static_cast<uchar>(std::min(255.0, 255.0 * m / max_speed)),
                                          ok ? 255 : 0);
    }
  }
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  return bgr;
}

}  // namespace s3o
