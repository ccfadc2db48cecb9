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

// A subject half behind a post: the mask holds the part left of it; the part right of it
// (it came out first) has the marked frame's colours and moves against the background.
namespace {

struct HalfBehindAPost {
  cv::Mat image, pull, mask, right, truth;
  ColourModels key;
  double area = 0;
};

HalfBehindAPost half_behind_a_post() {
  const auto clip = testing::moving_subject(12, cv::Size(240, 160));
  HalfBehindAPost b;
  b.key = fit_colour_models(clip.frames[0], clip.masks[0], 5, 0, 1);
  b.area = cv::countNonZero(clip.masks[0]);
  b.image = clip.frames[11].clone();
  b.truth = clip.masks[11];
  const cv::Rect s = cv::boundingRect(b.truth);
  const int post = s.x + s.width / 2;  // a grey post 12 pixels wide through the middle
  const cv::Rect bar(post - 6, 0, 12, b.image.rows);
  b.image(bar).setTo(cv::Scalar(128, 128, 128));
  cv::Mat left = b.truth.clone(), right = b.truth.clone();
  left.colRange(post - 6, left.cols).setTo(0);
  right.colRange(0, post + 6).setTo(0);
  b.mask = left;
  b.right = right;
  // Still background and post; the subject moves 3 pixels a frame.
  b.pull = cv::Mat(b.image.size(), CV_32FC2, cv::Scalar(0, 0));
  b.pull.setTo(cv::Scalar(-3, 0), left | right);
  return b;
}

}  // namespace

TEST(RecoveryEmerged, FindsThePartBeyondThePost) {
  const HalfBehindAPost b = half_behind_a_post();
  const cv::Mat parts = emerged_parts(b.image, b.pull, b.mask, b.key, b.area, RedetectOptions(),
                                      EmergedOptions());
  EXPECT_GT(testing::iou(parts, b.right), 0.8);
  EXPECT_EQ(cv::countNonZero(parts & b.mask), 0);  // only what the mask lacks
}

TEST(RecoveryEmerged, NothingBeyondTheReachOrOutsideTheRegion) {
  const HalfBehindAPost b = half_behind_a_post();
  EmergedOptions near;
  near.reach = 0.02;  // under 3 pixels: the post (12 pixels) is wider
  EXPECT_EQ(cv::countNonZero(emerged_parts(b.image, b.pull, b.mask, b.key, b.area,
                                           RedetectOptions(), near)), 0);
  const cv::Rect elsewhere(0, 0, 40, 40);
  EXPECT_EQ(cv::countNonZero(emerged_parts(b.image, b.pull, b.mask, b.key, b.area,
                                           RedetectOptions(), EmergedOptions(), elsewhere)), 0);
}

TEST(RecoveryEmerged, WeakEvidenceIsNotEnough) {
  const HalfBehindAPost b = half_behind_a_post();
  // Without the motion the colours alone (at most 4) do not reach the default 4.5.
  const cv::Mat still(b.image.size(), CV_32FC2, cv::Scalar(0, 0));
  EXPECT_EQ(cv::countNonZero(emerged_parts(b.image, still, b.mask, b.key, b.area,
                                           RedetectOptions(), EmergedOptions())), 0);
}

// The subject walks behind a post 20 pixels wide: frame by frame the mask keeps only the
// part left of the post, since the warped mask cannot cross it, while the part that went
// first comes out on the right; the parts seen again beside the post keep the whole subject.
TEST(RecoveryPropagation, PartsSeenAgainBesideAPost) {
  const auto clip = testing::behind_a_post(30, cv::Size(320, 200), 3.0, 150, 20);
  SegmentationOptions o = options_for(clip);
  const auto masks = segment_video(clip.frames, clip.frames[0].size(), o);
  EXPECT_GT(mean_iou(masks, clip.masks, 0, 29), 0.9);
  o.emerge_evidence = 0;
  const auto plain = segment_video(clip.frames, clip.frames[0].size(), o);
  EXPECT_LT(mean_iou(plain, clip.masks, 0, 29), 0.8);
}

TEST(RecoveryOptions, BadSettingsAreNamed) {
  SegmentationOptions o;
  o.box_x1 = o.box_y1 = 10;
  auto expect_named = [](const SegmentationOptions& bad, const std::string& setting) {
    try {
      bad.Check();
      FAIL() << "no error for " << setting;
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(setting), std::string::npos) << e.what();
    }
  };
  o.lost_fraction = 1.5;
  expect_named(o, "lost fraction");
  o.lost_fraction = 0.7;
  o.emerge_reach = 0;
  expect_named(o, "beside an occluder");
}

}  // namespace s3o
