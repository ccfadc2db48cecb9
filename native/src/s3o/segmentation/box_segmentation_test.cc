#include "s3o/segmentation/box_segmentation.h"

#include <gtest/gtest.h>

#include "s3o/segmentation/test_clips.h"

namespace s3o {
namespace {

// A whole-frame background model too coarse to hold the hedge behind the subject (two
// Gaussians for a many-coloured frame, as eight are for DAVIS's horsejump-high) leaves
// hedge with the subject; the bands beside the box know it and take it out.
TEST(BoxSegmentation, BandsBesideTheBoxTakeOutTheHorizon) {
  const testing::SyntheticClip clip = testing::subject_before_hedge();
  const cv::Rect box = cv::boundingRect(clip.masks[0]);
  BoxSegmentationOptions plain;
  plain.background_bands = 0;
  plain.motion_weight = 0;  // a still frame
  plain.background_components = 2;
  BoxSegmentationOptions banded = plain;
  banded.background_bands = 8;
  const double j_plain = testing::iou(segment_box(clip.frames, 0, box, cv::Mat(), plain), clip.masks[0]);
  const double j_banded = testing::iou(segment_box(clip.frames, 0, box, cv::Mat(), banded), clip.masks[0]);
  EXPECT_LT(j_plain, 0.88);
  EXPECT_GT(j_banded, 0.9);
}

// The banded result stands only when it takes out part of the plain one, not most of it:
// with no drop allowed, the plain result comes back.
TEST(BoxSegmentation, BandsThatTakeOutTooMuchAreRefused) {
  const testing::SyntheticClip clip = testing::subject_before_hedge();
  const cv::Rect box = cv::boundingRect(clip.masks[0]);
  BoxSegmentationOptions plain;
  plain.background_bands = 0;
  plain.motion_weight = 0;
  plain.background_components = 2;
  BoxSegmentationOptions refused = plain;
  refused.background_bands = 8;
  refused.background_drop_max = 0.01;
  const cv::Mat a = segment_box(clip.frames, 0, box, cv::Mat(), plain);
  const cv::Mat b = segment_box(clip.frames, 0, box, cv::Mat(), refused);
  EXPECT_EQ(cv::countNonZero(a != b), 0);
}

// A subject moving at 4 over a box otherwise still (-1): the mask of the subject alone
// stands out by 5; half of it, the other half counted with the rest, by less.
TEST(BoxSegmentation, MotionContrastOfAConstructedCase) {
  const cv::Rect box(10, 10, 40, 20);
  cv::Mat motion(60, 80, CV_32F, cv::Scalar(-1));
  motion(cv::Rect(20, 15, 20, 10)).setTo(4);
  motion(cv::Rect(0, 0, 5, 5)).setTo(100);  // outside the box: not counted
  cv::Mat subject = cv::Mat::zeros(motion.size(), CV_8UC1);
  subject(cv::Rect(20, 15, 20, 10)).setTo(255);
  EXPECT_NEAR(motion_contrast(motion, subject, box), 5.0, 1e-9);
  cv::Mat half = cv::Mat::zeros(motion.size(), CV_8UC1);
  half(cv::Rect(20, 15, 10, 10)).setTo(255);
  // Inside 4; the rest of the box: 100 pixels at 4 and 600 at -1, mean -2/7.
  EXPECT_NEAR(motion_contrast(motion, half, box), 4.0 + 2.0 / 7.0, 1e-9);
  // No subject in the box: the subject's side counts 0, the box's mean is (200*4-600)/800.
  EXPECT_NEAR(motion_contrast(motion, cv::Mat::zeros(motion.size(), CV_8UC1), box), -0.25, 1e-9);
}

// Of the subject with still background added, the subject alone and half the subject, the
// subject alone moves most against the rest of the box; with no motion cue, the first.
TEST(BoxSegmentation, MostMovingKeepsTheSubjectThatMoves) {
  const cv::Rect box(10, 10, 40, 20);
  cv::Mat motion(60, 80, CV_32F, cv::Scalar(-1));
  motion(cv::Rect(20, 15, 20, 10)).setTo(4);
  std::vector<cv::Mat> masks(3);
  for (auto& m : masks) m = cv::Mat::zeros(motion.size(), CV_8UC1);
  masks[0](cv::Rect(15, 12, 30, 16)).setTo(255);
  masks[1](cv::Rect(20, 15, 20, 10)).setTo(255);
  masks[2](cv::Rect(20, 15, 10, 10)).setTo(255);
  EXPECT_EQ(most_moving(masks, motion, box), 1u);
  EXPECT_EQ(most_moving(masks, cv::Mat(), box), 0u);
}

}  // namespace
}  // namespace s3o
