#include "s3o/flow/flow.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/core/testing.h"

namespace s3o {
namespace {

// `image` moved right by dx and down by dy (content at p goes to p + (dx, dy)).
cv::Mat shifted(const cv::Mat& image, double dx, double dy) {
  cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
  cv::Mat out;
  cv::warpAffine(image, out, m, image.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return out;
}

cv::Scalar inner_mean(const cv::Mat& flow) {
  const int b = 16;
  return cv::mean(flow(cv::Rect(b, b, flow.cols - 2 * b, flow.rows - 2 * b)));
}

}  // namespace

// The convention LASR got upside down (ViSER issue 7): content moving right and down
// gives positive x and y forward flow, and negative backward flow.
class FlowConvention : public ::testing::TestWithParam<std::string> {};

TEST_P(FlowConvention, SyntheticShiftHasTheKnownDirection) {
  const cv::Mat a = testing::texture(cv::Size(160, 120), 7);
  const cv::Mat b = shifted(a, 3, -2);
  FlowOptions o;
  o.method = GetParam();
  const cv::Scalar fwd = inner_mean(compute_flow(a, b, o));
  const cv::Scalar bwd = inner_mean(compute_flow(b, a, o));
  EXPECT_NEAR(fwd[0], 3, 0.3);
  EXPECT_NEAR(fwd[1], -2, 0.3);
  EXPECT_NEAR(bwd[0], -3, 0.3);
  EXPECT_NEAR(bwd[1], 2, 0.3);
}

INSTANTIATE_TEST_SUITE_P(Methods, FlowConvention,
                         ::testing::Values("dis", "farneback", "pcaflow", "rlof"));

TEST(Flow, WarpBackwardUndoesTheMotion) {
  const cv::Mat a = testing::texture(cv::Size(120, 90), 3);
  const cv::Mat b = shifted(a, 4, 0);
  cv::Mat flow(a.size(), CV_32FC2, cv::Scalar(4, 0));
  cv::Mat back = warp_backward(b, flow);  // back(p) = b(p + 4) = a(p)
  cv::Mat diff;
  cv::absdiff(back(cv::Rect(10, 10, 90, 70)), a(cv::Rect(10, 10, 90, 70)), diff);
  EXPECT_LT(cv::mean(diff)[0], 1.0);
}

TEST(Flow, ConsistencyMarksOcclusionAndTheFrameEdge) {
  // Forward +5 everywhere; backward agrees except in a block where it is garbage.
  cv::Mat fwd(60, 80, CV_32FC2, cv::Scalar(5, 0));
  cv::Mat bwd(60, 80, CV_32FC2, cv::Scalar(-5, 0));
  bwd(cv::Rect(30, 20, 20, 20)).setTo(cv::Scalar(7, 3));
  FlowOptions o;
  cv::Mat valid = consistency_mask(fwd, bwd, o);
  EXPECT_EQ(valid.at<uchar>(10, 10), 255);
  EXPECT_EQ(valid.at<uchar>(30, 35), 0);   // lands in the garbage block (x + 5 in 30..49)
  EXPECT_EQ(valid.at<uchar>(30, 78), 0);   // flows out of the frame
}

TEST(Flow, VideoFlowOfAMovingDisc) {
  testing::TempDir dir;
  const cv::Size size(160, 96);
  testing::write_moving_disc(dir / "clip", 4, size, 3);
  std::vector<cv::Mat> frames;
  for (int t = 0; t < 4; ++t) {
    char name[32];
    std::snprintf(name, sizeof name, "/%05d.png", t);
    frames.push_back(cv::imread(dir / "clip/frames" + std::string(name)));
  }
  FlowOptions o;
  Flow f = compute_video_flow(frames, o);
  ASSERT_EQ(f.forward.size(), 3u);
  ASSERT_EQ(f.backward_valid.size(), 3u);
  // Centre of the disc at frame 1 moves 3 px right; the static background does not move.
  const cv::Vec2f centre = f.forward[1].at<cv::Vec2f>(48, 53 + 3);
  EXPECT_NEAR(centre[0], 3, 0.5);
  EXPECT_NEAR(centre[1], 0, 0.5);
  const cv::Vec2f corner = f.forward[1].at<cv::Vec2f>(10, 150);
  EXPECT_NEAR(corner[0], 0, 0.5);
  EXPECT_GT(cv::countNonZero(f.forward_valid[1]), 0.8 * size.area());
  // Same input, same settings, same threads: the same result.
  Flow again = compute_video_flow(frames, o);
  EXPECT_EQ(cv::norm(f.forward[2], again.forward[2], cv::NORM_INF), 0);
}

TEST(Flow, CancelStopsTheWork) {
  std::vector<cv::Mat> frames(6, testing::texture(cv::Size(64, 48), 1));
  auto token = std::make_shared<CancelToken>();
  token->cancel();
  EXPECT_THROW(compute_video_flow(frames, FlowOptions(), Progress(nullptr, token)), Cancelled);
}

TEST(Flow, UnknownMethodIsAnInputError) {
  FlowOptions o;
  o.method = "raft";
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace s3o
