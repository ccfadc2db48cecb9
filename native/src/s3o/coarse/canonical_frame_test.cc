#include "s3o/coarse/canonical_frame.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/skeleton2d/test_shapes.h"

namespace s3o {
namespace {

constexpr double kDeg = M_PI / 180.0;

// The quadruped turning from a front view (90 degrees) through the side view (0) on.
std::vector<Skeleton2D> turning_sequence(const std::vector<double>& yaws_deg) {
  std::vector<Skeleton2D> out;
  for (double yaw : yaws_deg) out.push_back(skeleton2d(testing_shapes::quadruped(cv::Size(640, 400), yaw * kDeg)));
  return out;
}

TEST(CanonicalFrame, SideViewOfATurningQuadruped) {
  const std::vector<double> yaws = {90, 70, 50, 30, 15, 0, -15, -35, -60, -85};
  const auto skeletons = turning_sequence(yaws);
  // Each frame's own ratio (the paper's rule): a turn of 20 degrees a frame leaves
  // nothing to smooth over.
  CanonicalFrameOptions o;
  o.smoothing = 0;
  const CanonicalFrameChoice c = choose_canonical_frame(skeletons, o);
  EXPECT_EQ(c.frame, 5) << c.reason;
  ASSERT_EQ(c.ratios.size(), yaws.size());
  // The ratio is what the paper says: largest at the side view, small at the front view.
  EXPECT_GT(c.ratios[5], 1.2);
  EXPECT_LT(c.ratios[0], 0.8);
  EXPECT_FALSE(c.reason.empty());
}

TEST(CanonicalFrame, BorderFramesAreAvoided) {
  auto skeletons = turning_sequence({60, 0, 20});
  // The side view slides half out of the frame.
  cv::Mat m = testing_shapes::quadruped(cv::Size(640, 400), 0);
  cv::Mat shifted = cv::Mat::zeros(m.size(), m.type());
  m(cv::Rect(200, 0, 440, 400)).copyTo(shifted(cv::Rect(0, 0, 440, 400)));
  skeletons[1] = skeleton2d(shifted);
  ASSERT_TRUE(skeletons[1].touches_border);
  EXPECT_EQ(choose_canonical_frame(skeletons).frame, 2);
  CanonicalFrameOptions o;
  o.avoid_border = false;
  o.ratio_tolerance = 0;
  const int f = choose_canonical_frame(skeletons, o).frame;
  EXPECT_EQ(f, skeletons[1].extent_ratio() > skeletons[2].extent_ratio() ? 1 : 2);
  // When every frame touches the border, one is still chosen.
  EXPECT_GE(choose_canonical_frame({skeletons[1]}).frame, 0);
}

// The side view of the quadruped with its far legs hidden behind the near ones (4 endpoints).
cv::Mat far_legs_hidden(cv::Size size) {
  cv::Mat hidden = cv::Mat::zeros(size, CV_8UC1);
  for (const auto& c : testing_shapes::quadruped_parts()) {
    if (c.r == 12 && c.a.z() < 0) continue;  // far legs
    cv::line(hidden, testing_shapes::project(c.a, 0, size), testing_shapes::project(c.b, 0, size), 255,
             static_cast<int>(2 * c.r));
  }
  return hidden;
}

// `m` stretched sideways by `factor` about its centre, as a long stride stretches a real view.
cv::Mat stretched(const cv::Mat& m, double factor) {
  cv::Mat wide;
  cv::resize(m, wide, cv::Size(), factor, 1.0, cv::INTER_NEAREST);
  return wide(cv::Rect((wide.cols - m.cols) / 2, 0, m.cols, m.rows)).clone();
}

TEST(CanonicalFrame, QualityBreaksTies) {
  // Same extent, but one view hides two legs behind the others: the full one wins, even
  // though it comes later.
  const cv::Size size(640, 400);
  const cv::Mat hidden = far_legs_hidden(size);
  std::vector<Skeleton2D> skeletons = {skeleton2d(hidden), skeleton2d(testing_shapes::quadruped(size, 0))};
  ASSERT_EQ(skeletons[0].num_endpoints(), 4);
  ASSERT_EQ(skeletons[1].num_endpoints(), 6);
  EXPECT_EQ(choose_canonical_frame(skeletons).frame, 1);
  // Without a tolerance the paper's rule alone decides.
  CanonicalFrameOptions o;
  o.ratio_tolerance = 0;
  const int f = choose_canonical_frame(skeletons, o).frame;
  EXPECT_EQ(f, skeletons[0].extent_ratio() > skeletons[1].extent_ratio() ? 0 : 1);
}

// A slow turn through the side view (frame 8) in steps of 5 degrees; two frames 25
// degrees off are stretched sideways as a long stride stretches a real one. Their own
// ratio is the best, the smoothed ratio still peaks at the side view.
TEST(CanonicalFrame, SmoothingFindsTheSideViewPastAStride) {
  const cv::Size size(640, 400);
  std::vector<Skeleton2D> skeletons;
  for (int i = 0; i < 17; ++i) {
    const double yaw = (40 - 5 * i) * kDeg;
    cv::Mat m = testing_shapes::quadruped(size, yaw);
    skeletons.push_back(skeleton2d(i == 3 || i == 13 ? stretched(m, 1.12) : m));
  }
  for (const auto& s : skeletons) ASSERT_FALSE(s.touches_border);
  ASSERT_GT(skeletons[3].extent_ratio(), skeletons[8].extent_ratio());
  CanonicalFrameOptions o;
  o.smoothing = 3;
  const CanonicalFrameChoice c = choose_canonical_frame(skeletons, o);
  EXPECT_NEAR(c.frame, 8, 1) << c.reason;
  ASSERT_EQ(c.smoothed.size(), skeletons.size());
  EXPECT_GT(c.smoothed[8], c.smoothed[2]);
  // Only the frames near the smoothed peak compete.
  ASSERT_FALSE(c.candidates.empty());
  for (int t : c.candidates) EXPECT_LE(std::abs(t - 8), 4) << t;
  // Each frame's own ratio picks a stretched one.
  o.smoothing = 0;
  const int raw = choose_canonical_frame(skeletons, o).frame;
  EXPECT_TRUE(raw == 3 || raw == 13) << raw;
  o.smoothing = -1;
  EXPECT_THROW(o.Check(), InputError);
}

// Two side views, at the start and at the end of a clip, with a turn between them: the
// first shows all four legs, the second hides the far ones and is stretched a little wider,
// so its smoothed ratio peaks 1 % higher (as horsejump-high's jump peaks against its approach,
// by a margin the working size decides).
TEST(CanonicalFrame, PeaksOfAboutTheSameHeightAllCompete) {
  const cv::Size size(640, 400);
  auto clip = [&](double stretch) {
    std::vector<Skeleton2D> skeletons;
    for (int i = 0; i < 5; ++i) skeletons.push_back(skeleton2d(testing_shapes::quadruped(size, 0)));
    for (int i = 0; i < 7; ++i) skeletons.push_back(skeleton2d(testing_shapes::quadruped(size, 60 * kDeg)));
    for (int i = 0; i < 5; ++i) skeletons.push_back(skeleton2d(stretched(far_legs_hidden(size), stretch)));
    return skeletons;
  };
  CanonicalFrameOptions o;
  o.smoothing = 2;
  const auto close = clip(1.01);
  ASSERT_EQ(close.front().num_endpoints(), 6);
  ASSERT_EQ(close.back().num_endpoints(), 4);
  const CanonicalFrameChoice c = choose_canonical_frame(close, o);
  ASSERT_GT(c.smoothed[14], c.smoothed[2]);
  EXPECT_LT(c.smoothed[14], 1.02 * c.smoothed[2]);
  // Both peaks count, and the view that shows every leg wins.
  ASSERT_EQ(c.peaks.size(), 2u) << c.reason;
  EXPECT_LE(c.peaks[0], 4);
  EXPECT_GE(c.peaks[1], 12);
  EXPECT_LE(c.frame, 4) << c.reason;
  EXPECT_NE(c.reason.find(" and "), std::string::npos) << c.reason;
  // One peak only, as before peak_tolerance: the higher peak's frames alone compete.
  o.peak_tolerance = 0;
  const CanonicalFrameChoice single = choose_canonical_frame(close, o);
  EXPECT_EQ(single.peaks.size(), 1u);
  EXPECT_GE(single.frame, 12) << single.reason;
  // A peak 10 % lower is left out: the wider view's frames alone compete.
  o.peak_tolerance = 0.02;
  const CanonicalFrameChoice far = choose_canonical_frame(clip(1.1), o);
  EXPECT_EQ(far.peaks.size(), 1u) << far.reason;
  EXPECT_GE(far.frame, 12) << far.reason;
  o.peak_tolerance = 1;
  EXPECT_THROW(o.Check(), InputError);
}

TEST(CanonicalFrame, UserChoiceAndErrors) {
  const auto skeletons = turning_sequence({90, 0, 45});
  CanonicalFrameOptions o;
  o.frame = 2;
  const CanonicalFrameChoice user = choose_canonical_frame(skeletons, o);
  EXPECT_EQ(user.frame, 2);
  // the side views are still named, for the user to try another: here the side view, frame 1
  EXPECT_EQ(user.candidates, choose_canonical_frame(skeletons).candidates);
  EXPECT_EQ(user.candidates, std::vector<int>{1});
  EXPECT_NE(user.reason.find("chosen by the user"), std::string::npos) << user.reason;
  o.frame = 3;
  EXPECT_THROW(choose_canonical_frame(skeletons, o), InputError);
  o.frame = -2;
  EXPECT_THROW(o.Check(), InputError);
  EXPECT_THROW(choose_canonical_frame({}), InputError);
  o = {};
  o.ratio_tolerance = 1.5;
  EXPECT_THROW(choose_canonical_frame(skeletons, o), InputError);
  // Blobs only (ratio 0 everywhere): still a frame, the first.
  cv::Mat disc = cv::Mat::zeros(200, 200, CV_8UC1);
  cv::circle(disc, cv::Point(100, 100), 50, 255, cv::FILLED);
  EXPECT_EQ(choose_canonical_frame({skeleton2d(disc), skeleton2d(disc)}).frame, 0);
}

TEST(CanonicalFrame, MostPairedCandidateIsTheFallback) {
  CanonicalFrameChoice choice;
  choice.ratios = {2.0, 1.1, 1.5, 1.5, 0.9};
  choice.candidates = {0, 1, 2, 3, 4};
  // Frame 0 (the widest) was not lifted; frames 2 and 3 pair two limbs each, and the
  // earlier of equal ratios wins.
  EXPECT_EQ(most_paired_frame({-1, 1, 2, 2, 0}, choice), 2);
  // More pairs beat a larger ratio.
  EXPECT_EQ(most_paired_frame({-1, 1, 2, 3, 0}, choice), 3);
  // Equal pairs: the larger ratio.
  choice.ratios[3] = 1.6;
  EXPECT_EQ(most_paired_frame({-1, 1, 2, 2, 0}, choice), 3);
  // No frame pairs anything: no fallback.
  EXPECT_EQ(most_paired_frame({-1, 0, 0, -1, 0}, choice), -1);
  // Only candidates (side views near the peak) count, whatever the others pair.
  choice.candidates = {0, 1, 4};
  EXPECT_EQ(most_paired_frame({-1, 1, 2, 3, 0}, choice), 1);
  choice.candidates = {0, 4};
  EXPECT_EQ(most_paired_frame({-1, 1, 2, 3, 0}, choice), -1);
  EXPECT_THROW(most_paired_frame({1, 2}, choice), Error);
  choice.candidates = {7};
  EXPECT_THROW(most_paired_frame({-1, 1, 2, 3, 0}, choice), Error);
}

}  // namespace
}  // namespace s3o
