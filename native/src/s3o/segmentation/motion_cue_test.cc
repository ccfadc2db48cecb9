#include "s3o/segmentation/motion_cue.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace s3o {

// Background still, the body moving 2 pixels right, a "limb" moving 6 pixels down (unlike
// both): the limb votes background by default (nearer the still background) and subject
// with the outlier rule.
TEST(MotionCue, LimbMovingUnlikeBothModels) {
  const cv::Size size(160, 120);
  cv::Mat pull(size, CV_32FC2, cv::Scalar(0, 0));
  cv::Mat warped = cv::Mat::zeros(size, CV_8UC1);
  const cv::Rect body(40, 30, 60, 40), limb(100, 45, 20, 10);
  warped(body).setTo(255);
  warped(limb).setTo(255);
  pull(body).setTo(cv::Scalar(2, 0));
  pull(limb).setTo(cv::Scalar(0, 6));
  MotionCueOptions o;
  const cv::Mat plain = motion_log_odds(pull, warped, o);
  EXPECT_GT(plain.at<float>(50, 70), 0.5f);   // body: subject
  EXPECT_LT(plain.at<float>(10, 10), -0.5f);  // background
  EXPECT_LT(plain.at<float>(50, 110), 0.f);   // limb: nearer the background
  o.outlier = 3;
  const cv::Mat robust = motion_log_odds(pull, warped, o);
  EXPECT_GT(robust.at<float>(50, 110), 0.5f);
  EXPECT_GT(robust.at<float>(50, 70), 0.5f);
  EXPECT_LT(robust.at<float>(10, 10), -0.5f);
}

}  // namespace s3o
