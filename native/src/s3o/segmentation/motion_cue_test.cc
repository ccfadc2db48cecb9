#include "s3o/segmentation/motion_cue.h"

#include <cmath>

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

// The warped mask drifted onto background: most of it (the drift) moves with the panning
// background, the true body (a quarter, inside it) holds still in the frame as the camera follows
// it. The plain fit takes the drift's motion for the subject's, the models agree and the
// cue is silent on the body; fitted to the strays, it calls the body subject and the drift
// background. Under a still camera the rule stays off.
TEST(MotionCue, DriftOntoBackgroundUnderAMovingCamera) {
  const cv::Size size(200, 150);
  cv::Mat pull(size, CV_32FC2, cv::Scalar(4, 0));
  cv::Mat warped = cv::Mat::zeros(size, CV_8UC1);
  const cv::Rect drift(30, 30, 120, 90), body(65, 50, 50, 50);  // the body within the drift
  warped(drift).setTo(255);
  pull(body).setTo(cv::Scalar(0, 0));
  MotionCueOptions o;
  const cv::Mat plain = motion_log_odds(pull, warped, o);
  EXPECT_LT(std::abs(plain.at<float>(75, 90)), 0.5f);  // body: silent
  o.stray_fraction = 0.15;
  const cv::Mat strays = motion_log_odds(pull, warped, o);
  EXPECT_GT(strays.at<float>(75, 90), 0.5f);   // body (row 75, column 90)
  EXPECT_LT(strays.at<float>(40, 40), -0.5f);   // drift
  EXPECT_LT(strays.at<float>(10, 10), -0.5f);   // background

  // A still camera: the background and the drift hold still, the body moves.
  cv::Mat still(size, CV_32FC2, cv::Scalar(0, 0));
  still(body).setTo(cv::Scalar(3, 0));
  MotionCueOptions off;
  const cv::Mat a = motion_log_odds(still, warped, off);
  const cv::Mat b = motion_log_odds(still, warped, o);
  EXPECT_EQ(cv::countNonZero(a != b), 0);
}

}  // namespace s3o
