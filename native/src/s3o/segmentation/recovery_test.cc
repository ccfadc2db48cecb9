#include "s3o/segmentation/recovery.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s3o/segmentation/segmentation.h"
#include "s3o/segmentation/test_clips.h"

namespace s3o {
namespace {

double mean_iou(const std::vector<cv::Mat>& a, const std::vector<cv::Mat>& b, int from, int to) {
  double sum = 0;
  for (int t = from; t <= to; ++t) sum += testing::iou(a[t], b[t]);
  return sum / (to - from + 1);
}

SegmentationOptions options_for(const testing::SyntheticClip& clip) {
  SegmentationOptions o;
  o.working_size = 0;
  const cv::Rect r = cv::boundingRect(clip.masks[0]);
  o.box_x0 = std::max(0, r.x - 3), o.box_y0 = std::max(0, r.y - 3);
  o.box_x1 = std::min(clip.masks[0].cols, r.x + r.width + 3);
  o.box_y1 = std::min(clip.masks[0].rows, r.y + r.height + 3);
  return o;
}

}  // namespace

TEST(RecoveryLoss, ACollapseCountsAsLostUntilFound) {
  LossTracker loss(0.7, 8);
  for (double a : {100.0, 102.0, 98.0}) EXPECT_FALSE(loss.update(a));
  EXPECT_TRUE(loss.update(40));  // below 0.7 of the recent largest (102)
  EXPECT_DOUBLE_EQ(loss.reference_area(), 102);
  EXPECT_TRUE(loss.update(10));  // stays lost, the reference kept
  EXPECT_DOUBLE_EQ(loss.reference_area(), 102);
  loss.found(90);
  EXPECT_FALSE(loss.lost());
  EXPECT_FALSE(loss.update(88));
}

TEST(RecoveryLoss, SlowShrinkingIsNotALoss) {
  LossTracker loss(0.7, 8);
  double a = 1000;
  for (int t = 0; t < 30; ++t, a *= 0.97) EXPECT_FALSE(loss.update(a)) << "frame " << t;
}

// The subject is out of sight on frames 5 to 11 (as behind a background-coloured
// occluder) and comes back on frame 12, 42 pixels on: the area cap keeps the warped mask
// where it vanished (a ghost), which propagation alone takes frames to leave; recovery
// finds the subject at once.
TEST(RecoveryPropagation, SubjectFoundAgainAfterBeingHidden) {
  const auto clip = testing::moving_subject(18, cv::Size(240, 160), 6.0, 5, 11);
  SegmentationOptions o = options_for(clip);
  const auto masks = segment_video(clip.frames, clip.frames[0].size(), o);
  EXPECT_GT(mean_iou(masks, clip.masks, 0, 4), 0.8);
  EXPECT_GT(mean_iou(masks, clip.masks, 12, 14), 0.8);
  o.recover = false;
  const auto plain = segment_video(clip.frames, clip.frames[0].size(), o);
  EXPECT_LT(mean_iou(plain, clip.masks, 12, 14), 0.6);
}

// redetect_subject finds the one piece that has the key colours inside the search region,
// and nothing when the region holds none.
TEST(RecoveryRedetect, FindsTheSubjectInTheRegionOnly) {
  const auto clip = testing::moving_subject(12, cv::Size(240, 160));
  ColourModels key = fit_colour_models(clip.frames[0], clip.masks[0], 5, 0, 1);
  const cv::Mat pull(clip.frames[11].size(), CV_32FC2, cv::Scalar(1, 0));
  const cv::Mat empty = cv::Mat::zeros(clip.frames[11].size(), CV_8UC1);
  const double area = cv::countNonZero(clip.masks[0]);
  RedetectOptions ro;
  const cv::Mat found = redetect_subject(clip.frames[11], pull, empty, key, area, ro);
  ASSERT_FALSE(found.empty());
  EXPECT_GT(testing::iou(found, clip.masks[11]), 0.7);
  const cv::Rect subject = cv::boundingRect(clip.masks[11]);
  const cv::Rect elsewhere(0, 0, std::max(1, subject.x - 10), 40);
  EXPECT_TRUE(redetect_subject(clip.frames[11], pull, empty, key, area, ro, elsewhere).empty());
}

TEST(RecoveryOptions, BadSettingsAreNamed) {
  SegmentationOptions o;
  o.box_x1 = o.box_y1 = 10;
  o.lost_fraction = 1.5;
  try {
    o.Check();
    FAIL() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("lost fraction"), std::string::npos) << e.what();
  }
}

}  // namespace s3o
