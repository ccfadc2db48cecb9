#include "s3o/segmentation/local_classifiers.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s3o/core/testing.h"
#include "s3o/segmentation/colour_model.h"

namespace s3o {

// A red body with a dark blue leg over green ground; the previous mask missed the leg, so
// the windows along the body learn the leg's blue as background. The global subject
// model (fitted to the whole subject) knows it: with the anchor the leg's colour no longer
// reads as sure background, while the green ground still does.
TEST(LocalClassifiers, AnchorKeepsAColourTheLastMaskMissed) {
  const cv::Size size(160, 120);
  cv::Mat noise = testing::texture(size, 5), image(size, CV_8UC3);
  cv::Mat n;
  noise.convertTo(n, CV_32FC3, 0.15);
  cv::Mat ground(size, CV_32FC3, cv::Scalar(40, 150, 40)), body(size, CV_32FC3, cv::Scalar(40, 40, 190)),
      leg(size, CV_32FC3, cv::Scalar(120, 30, 20));
  cv::Mat whole = cv::Mat::zeros(size, CV_8UC1), missed = cv::Mat::zeros(size, CV_8UC1);
  cv::rectangle(whole, cv::Rect(40, 30, 80, 40), 255, cv::FILLED);
  cv::rectangle(missed, cv::Rect(50, 70, 14, 30), 255, cv::FILLED);  // the leg, below the body
  cv::Mat f = ground.clone();
  body.copyTo(f, whole);
  leg.copyTo(f, missed);
  f += n;
  f.convertTo(image, CV_8UC3);
  const cv::Mat subject = whole | missed;
  const cv::Mat pull(size, CV_32FC2, cv::Scalar(0, 0));
  const ColourModel global_fg = fit_colour_model(colour_samples(image, subject, 4000), 3, 1);
  const ColourModel global_bg = fit_colour_model(colour_samples(image, subject == 0, 4000), 3, 2);
  LocalClassifierOptions o;
  o.mix_shape = false;
  const LocalProbability plain = local_probability(image, whole, image, whole, pull, global_fg, global_bg, o, 3);
  o.anchor = 0.3;
  const LocalProbability anchored = local_probability(image, whole, image, whole, pull, global_fg, global_bg, o, 3);
  const cv::Point in_leg(57, 80), on_ground(30, 80);
  ASSERT_GT(plain.covered.at<uchar>(in_leg), 0);
  ASSERT_GT(plain.covered.at<uchar>(on_ground), 0);
  EXPECT_LT(plain.colour.at<float>(in_leg), -4.f);      // the window's models alone: background
  EXPECT_GT(anchored.colour.at<float>(in_leg), -2.5f);  // anchored: no longer sure
  EXPECT_LT(anchored.colour.at<float>(on_ground), -4.f);
  EXPECT_GT(anchored.colour.at<float>(60, 50), 2.f);    // the body stays subject
}

}  // namespace s3o
