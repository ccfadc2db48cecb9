#include "s3o/skeleton2d/skeleton2d.h"

#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/skeleton2d/test_shapes.h"

namespace s3o {
namespace {

int count_kind(const Skeleton2D& s, Skeleton2DNodeKind kind) {
  int n = 0;
  for (const auto& node : s.nodes) n += node.kind == kind;
  return n;
}

// The skeleton is one tree: E = N - 1 and every node is reached from node 0.
void expect_tree(const Skeleton2D& s) {
  ASSERT_FALSE(s.nodes.empty());
  EXPECT_EQ(s.edges.size() + 1, s.nodes.size());
  std::vector<int> seen(s.nodes.size(), 0);
  std::vector<int> stack{0};
  seen[0] = 1;
  const auto inc = s.incidence();
  while (!stack.empty()) {
    const int n = stack.back();
    stack.pop_back();
    for (int e : inc[n]) {
      const int m = s.edges[e].a == n ? s.edges[e].b : s.edges[e].a;
      if (!seen[m]) { seen[m] = 1; stack.push_back(m); }
    }
  }
  for (size_t i = 0; i < seen.size(); ++i) EXPECT_TRUE(seen[i]) << "node " << i << " unreached";
  for (const auto& n : s.nodes) {
    EXPECT_TRUE(n.position.allFinite());
    EXPECT_GE(n.radius, 0);
  }
}

TEST(Skeleton2D, QuadrupedHasSixEndpoints) {
  const cv::Mat mask = testing_shapes::quadruped(cv::Size(640, 400));
  const Skeleton2D s = skeleton2d(mask);
  expect_tree(s);
  EXPECT_EQ(s.num_endpoints(), 6);  // four legs, head, tail
  EXPECT_FALSE(s.touches_border);
  EXPECT_GT(s.extent_ratio(), 1.0);
  // Every endpoint is at a tip: near a leg's foot, the head or the tail's end.
  const std::vector<cv::Point2d> tips = testing_shapes::quadruped_tips(cv::Size(640, 400));
  for (const auto& tip : tips) {
    double best = 1e9;
    for (const auto& n : s.nodes)
      if (n.kind == Skeleton2DNodeKind::kEndpoint)
        best = std::min(best, std::hypot(n.position.x() - tip.x, n.position.y() - tip.y));
    EXPECT_LT(best, 40) << "no endpoint near the tip at " << tip;
  }
}

TEST(Skeleton2D, NoisyBoundaryKeepsTheCount) {
  const cv::Size size(640, 400);
  for (unsigned seed : {1u, 2u, 3u}) {
    const cv::Mat mask = testing_shapes::roughen(testing_shapes::quadruped(size), 3, seed);
    const Skeleton2D s = skeleton2d(mask);
    expect_tree(s);
    EXPECT_EQ(s.num_endpoints(), 6) << "seed " << seed;
  }
  // Without smoothing the pruning alone still finds the limbs.
  Skeleton2DOptions raw;
  raw.smooth = 0;
  const Skeleton2D s = skeleton2d(testing_shapes::roughen(testing_shapes::quadruped(size), 3, 7), raw);
  EXPECT_EQ(s.num_endpoints(), 6);
}

TEST(Skeleton2D, DiscHasNoEndpoints) {
  cv::Mat mask = cv::Mat::zeros(300, 300, CV_8UC1);
  cv::circle(mask, cv::Point(150, 150), 80, 255, cv::FILLED);
  const Skeleton2D s = skeleton2d(mask);
  EXPECT_EQ(s.nodes.size(), 1u);
  EXPECT_TRUE(s.edges.empty());
  EXPECT_EQ(s.num_endpoints(), 0);
  EXPECT_NEAR(s.nodes[0].position.x(), 150.5, 3);
  EXPECT_NEAR(s.nodes[0].position.y(), 150.5, 3);
  EXPECT_NEAR(s.body_radius, 80, 2);
  EXPECT_EQ(s.extent_ratio(), 0);
  // A rough disc too.
  const Skeleton2D rough = skeleton2d(testing_shapes::roughen(mask, 3, 5));
  EXPECT_EQ(rough.num_endpoints(), 0);
}

TEST(Skeleton2D, ElongatedShapeIsOnePath) {
  cv::Mat mask = cv::Mat::zeros(300, 500, CV_8UC1);
  cv::ellipse(mask, cv::Point(250, 150), cv::Size(200, 40), 0, 0, 360, 255, cv::FILLED);
  const Skeleton2D s = skeleton2d(mask);
  expect_tree(s);
  EXPECT_EQ(s.num_endpoints(), 2);
  EXPECT_EQ(s.num_junctions(), 0);
  EXPECT_GT(s.extent_ratio(), 5);
  // Standing up, the same shape has a small ratio.
  cv::Mat upright;
  cv::transpose(mask, upright);
  EXPECT_LT(skeleton2d(upright).extent_ratio(), 0.2);
}

TEST(Skeleton2D, BendsSplitEdges) {
  // An L-shaped limb: one path with a bend node at the corner.
  cv::Mat mask = cv::Mat::zeros(400, 400, CV_8UC1);
  cv::line(mask, cv::Point(60, 60), cv::Point(60, 320), 255, 30);
  cv::line(mask, cv::Point(60, 320), cv::Point(330, 320), 255, 30);
  const Skeleton2D s = skeleton2d(mask);
  expect_tree(s);
  EXPECT_EQ(s.num_endpoints(), 2);
  EXPECT_GE(count_kind(s, Skeleton2DNodeKind::kBend), 1);
  bool corner = false;
  for (const auto& n : s.nodes)
    if (n.kind == Skeleton2DNodeKind::kBend && std::hypot(n.position.x() - 60, n.position.y() - 320) < 25)
      corner = true;
  EXPECT_TRUE(corner);
  Skeleton2DOptions straight;
  straight.bend = 0;
  EXPECT_EQ(skeleton2d(mask, straight).edges.size(), 1u);
}

TEST(Skeleton2D, DegenerateMasks) {
  // Empty: a clear error.
  EXPECT_THROW(skeleton2d(cv::Mat::zeros(100, 100, CV_8UC1)), InputError);
  EXPECT_THROW(skeleton2d(cv::Mat()), InputError);
  EXPECT_THROW(skeleton2d(cv::Mat::zeros(100, 100, CV_8UC3)), InputError);
  // One pixel: a blob.
  cv::Mat dot = cv::Mat::zeros(100, 100, CV_8UC1);
  dot.at<uchar>(50, 50) = 255;
  const Skeleton2D d = skeleton2d(dot);
  EXPECT_EQ(d.nodes.size(), 1u);
  EXPECT_EQ(d.num_endpoints(), 0);
  // A one-pixel line: a path along it.
  cv::Mat line = cv::Mat::zeros(100, 300, CV_8UC1);
  cv::line(line, cv::Point(20, 50), cv::Point(280, 50), 255, 1);
  const Skeleton2D l = skeleton2d(line);
  expect_tree(l);
  EXPECT_EQ(l.num_endpoints(), 2);
  EXPECT_GT(l.extent_ratio(), 50);
  // A diagonal one-pixel line.
  cv::Mat diag = cv::Mat::zeros(200, 200, CV_8UC1);
  cv::line(diag, cv::Point(10, 10), cv::Point(190, 170), 255, 1);
  EXPECT_EQ(skeleton2d(diag).num_endpoints(), 2);
  // A sliver three pixels thick.
  cv::Mat sliver = cv::Mat::zeros(100, 300, CV_8UC1);
  cv::rectangle(sliver, cv::Rect(10, 40, 280, 3), 255, cv::FILLED);
  const Skeleton2D sl = skeleton2d(sliver);
  expect_tree(sl);
  EXPECT_EQ(sl.num_endpoints(), 2);
  // All foreground: touches the border, gives a sensible tree.
  const Skeleton2D full = skeleton2d(cv::Mat(120, 200, CV_8UC1, cv::Scalar(255)));
  expect_tree(full);
  EXPECT_TRUE(full.touches_border);
  // A quadruped cut by the frame's bottom edge: touches the border, still a tree.
  const cv::Mat q = testing_shapes::quadruped(cv::Size(640, 400));
  const cv::Mat cut = q(cv::Rect(0, 0, 640, 300)).clone();
  const Skeleton2D c = skeleton2d(cut);
  expect_tree(c);
  EXPECT_TRUE(c.touches_border);
  EXPECT_EQ(c.num_endpoints(), 6);
  // Two blobs: only the larger counts.
  cv::Mat two = cv::Mat::zeros(200, 400, CV_8UC1);
  cv::circle(two, cv::Point(100, 100), 30, 255, cv::FILLED);
  cv::ellipse(two, cv::Point(280, 100), cv::Size(100, 25), 0, 0, 360, 255, cv::FILLED);
  const Skeleton2D t = skeleton2d(two);
  EXPECT_EQ(t.num_endpoints(), 2);
  EXPECT_GT(t.bbox.x, 150);
  // A ring: the hole is filled, so it is a disc.
  cv::Mat ring = cv::Mat::zeros(300, 300, CV_8UC1);
  cv::circle(ring, cv::Point(150, 150), 100, 255, 20);
  const Skeleton2D r = skeleton2d(ring);
  EXPECT_EQ(r.num_endpoints(), 0);
}

TEST(Skeleton2D, OptionsAreChecked) {
  Skeleton2DOptions o;
  o.thinning = "magic";
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.smooth = -1;
  EXPECT_THROW(skeleton2d(testing_shapes::quadruped(cv::Size(640, 400)), o), InputError);
  o = {};
  o.spur_local = std::nan("");
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.thinning = "zhangsuen";
  EXPECT_EQ(skeleton2d(testing_shapes::quadruped(cv::Size(640, 400)), o).num_endpoints(), 6);
}

TEST(Skeleton2D, PartLabelsFollowTheBranches) {
  const cv::Size size(640, 400);
  const cv::Mat mask = testing_shapes::quadruped(size);
  const Skeleton2D s = skeleton2d(mask);
  const cv::Mat labels = part_labels(mask, s);
  ASSERT_EQ(labels.type(), CV_32SC1);
  double lo = 0, hi = 0;
  cv::minMaxLoc(labels, &lo, &hi, nullptr, nullptr, mask > 0);
  EXPECT_GE(lo, 1);
  EXPECT_LE(hi, static_cast<double>(s.edges.size()));
  cv::minMaxLoc(labels, &lo, &hi, nullptr, nullptr, mask == 0);
  EXPECT_EQ(hi, 0);
  // A pixel at each foot belongs to the edge that ends at the endpoint nearest it.
  const auto inc = s.incidence();
  for (const auto& tip : testing_shapes::quadruped_tips(size)) {
    int nearest = -1;
    double best = 1e9;
    for (int n = 0; n < static_cast<int>(s.nodes.size()); ++n) {
      if (s.nodes[n].kind != Skeleton2DNodeKind::kEndpoint) continue;
      const double d = std::hypot(s.nodes[n].position.x() - tip.x, s.nodes[n].position.y() - tip.y);
      if (d < best) { best = d; nearest = n; }
    }
    ASSERT_GE(nearest, 0);
    // Step a little inside from the tip so the pixel is foreground.
    const cv::Point p(static_cast<int>(s.nodes[nearest].position.x()),
                      static_cast<int>(s.nodes[nearest].position.y()));
    ASSERT_GT(mask.at<uchar>(p), 0);
    EXPECT_EQ(labels.at<int>(p), inc[nearest][0] + 1);
  }
  // A blob is one part.
  cv::Mat disc = cv::Mat::zeros(200, 200, CV_8UC1);
  cv::circle(disc, cv::Point(100, 100), 50, 255, cv::FILLED);
  const cv::Mat dl = part_labels(disc, skeleton2d(disc));
  cv::minMaxLoc(dl, &lo, &hi, nullptr, nullptr, disc > 0);
  EXPECT_EQ(lo, 1);
  EXPECT_EQ(hi, 1);
  EXPECT_THROW(part_labels(cv::Mat::zeros(10, 10, CV_8UC1), s), InputError);
}

TEST(Skeleton2D, DrawingShowsTheSkeleton) {
  const cv::Mat mask = testing_shapes::quadruped(cv::Size(640, 400));
  const Skeleton2D s = skeleton2d(mask);
  const cv::Mat img = draw_skeleton2d(mask, s, part_labels(mask, s), "test");
  ASSERT_EQ(img.type(), CV_8UC3);
  ASSERT_EQ(img.size(), mask.size());
  // Endpoint dots are green.
  for (const auto& n : s.nodes) {
    if (n.kind != Skeleton2DNodeKind::kEndpoint) continue;
    const cv::Vec3b c = img.at<cv::Vec3b>(static_cast<int>(n.position.y()), static_cast<int>(n.position.x()));
    EXPECT_GT(c[1], 150);
    EXPECT_LT(c[2], 100);
  }
  EXPECT_THROW(draw_skeleton2d(cv::Mat(10, 10, CV_32FC1), s), InputError);
}

TEST(Skeleton2D, SameInputSameResult) {
  const cv::Mat mask = testing_shapes::roughen(testing_shapes::quadruped(cv::Size(640, 400)), 3, 9);
  const Skeleton2D a = skeleton2d(mask), b = skeleton2d(mask);
  ASSERT_EQ(a.nodes.size(), b.nodes.size());
  ASSERT_EQ(a.edges.size(), b.edges.size());
  for (size_t i = 0; i < a.nodes.size(); ++i) EXPECT_EQ(a.nodes[i].position, b.nodes[i].position);
}

}  // namespace
}  // namespace s3o
