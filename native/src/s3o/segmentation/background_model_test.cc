#include "s3o/segmentation/background_model.h"

#include <gtest/gtest.h>

#include "s3o/segmentation/test_clips.h"

namespace s3o {

namespace {

// The mean of `values` (CV_32F) where `where` (CV_8UC1) is set.
double mean_where(const cv::Mat& values, const cv::Mat& where) { return cv::mean(values, where)[0]; }

}  // namespace

// A still camera: where the subject is away in most frames, the median is the background
// itself, and the cue tells the subject from it though the two share their colours.
TEST(BackgroundModel, AStillCameraGivesTheBackgroundAndTheSubject) {
  const cv::Size size(320, 160);
  const auto clip = testing::moving_subject(31, size, 3.0, -1, -2, /*pan=*/0, /*camouflage=*/true);
  const BackgroundModel model = still_background(clip.frames, FlowOptions(), {});
  ASSERT_FALSE(model.empty());
  ASSERT_EQ(model.image.size(), size);
  ASSERT_EQ(model.spread.type(), CV_32F);
  // Pixels the subject covers in fewer than a third of the frames show the background in
  // the median; the frame without the subject is the background (the subject is pasted).
  cv::Mat covered = cv::Mat::zeros(size, CV_32F);
  for (const auto& m : clip.masks) cv::add(covered, 1.0, covered, m);
  const cv::Mat seldom = covered < 10;
  const cv::Mat never = covered == 0;
  cv::Mat error;
  cv::absdiff(model.image, clip.frames[0], error);
  cv::cvtColor(error, error, cv::COLOR_BGR2GRAY);
  EXPECT_LT(cv::mean(error, never & (clip.masks[0] == 0))[0], 1.0);
  // Seldom covered: the median sees past the subject, up to the rounding of ties.
  cv::Mat bad = (error > 8) & seldom & (clip.masks[0] == 0);
  EXPECT_LT(cv::countNonZero(bad), 0.01 * cv::countNonZero(seldom));
  // The cue on a frame: subject positive, background negative.
  const int t = 25;
  const cv::Mat cue = background_log_odds(clip.frames[t], model, cv::Rect(0, 0, size.width, size.height));
  ASSERT_EQ(cue.size(), size);
  EXPECT_GT(mean_where(cue, clip.masks[t]), 1.0);
  EXPECT_LT(mean_where(cue, (clip.masks[t] == 0) & seldom), -0.5);
  double lo, hi;
  cv::minMaxLoc(cue, &lo, &hi);
  EXPECT_GE(lo, -1.0);
  EXPECT_LE(hi, 4.0);
  // A region of interest gives that part of the same cue.
  const cv::Rect roi(40, 20, 100, 80);
  const cv::Mat part = background_log_odds(clip.frames[t], model, roi);
  EXPECT_EQ(cv::countNonZero(cv::abs(part - cue(roi)) > 1e-6f), 0);
  // The model sees the subject in its box.
  EXPECT_TRUE(sees_subject(model, clip.frames[t], cv::boundingRect(clip.masks[t])));
}

// A subject that hardly moves over the footage is in the median itself: the camera
// stands still, but the model does not see the subject and is not to be used.
TEST(BackgroundModel, ASubjectThatStaysIsNotSeen) {
  const cv::Size size(240, 160);
  const auto clip = testing::moving_subject(5, size, 1.0, -1, -2, /*pan=*/0, /*camouflage=*/true);
  const BackgroundModel model = still_background(clip.frames, FlowOptions(), {});
  ASSERT_FALSE(model.empty());
  EXPECT_FALSE(sees_subject(model, clip.frames[2], cv::boundingRect(clip.masks[2])));
  EXPECT_FALSE(sees_subject(BackgroundModel(), clip.frames[2], cv::boundingRect(clip.masks[2])));
}

// A camera that pans (a pixel a frame): the median means nothing, and there is no model.
TEST(BackgroundModel, AMovingCameraGivesNone) {
  const auto clip = testing::moving_subject(12, cv::Size(240, 160), 2.0);
  EXPECT_TRUE(still_background(clip.frames, FlowOptions(), {}).empty());
  // Too few frames for a median.
  const std::vector<cv::Mat> two(clip.frames.begin(), clip.frames.begin() + 2);
  EXPECT_TRUE(still_background(two, FlowOptions(), {}).empty());
}

}  // namespace s3o
