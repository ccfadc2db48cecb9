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

}  // namespace
}  // namespace s3o
