#include "s3o/coarse/coarse_shape.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/skeleton2d/test_shapes.h"

namespace s3o {
namespace {

constexpr double kDeg = M_PI / 180.0;

// Footage of the quadruped turning; frame 4 is the side view.
Footage turning_footage() {
  Footage f;
  const cv::Size size(480, 300);
  f.original_size = f.working_size = size;
  const std::vector<double> yaws = {80, 60, 40, 20, 0, -20, -45, -70};
  for (size_t i = 0; i < yaws.size(); ++i) {
    f.frame_names.push_back("frame_" + std::to_string(i));
    f.frames.push_back(testing_shapes::quadruped_frame(size, yaws[i] * kDeg, 0.75));
    f.masks.push_back(testing_shapes::quadruped(size, yaws[i] * kDeg, 0.75));
    f.bboxes.push_back(cv::boundingRect(f.masks.back()));
  }
  return f;
}

// Silhouette of the mesh through the camera guess.
cv::Mat mesh_silhouette(const CoarseShape& c, cv::Size size) {
  cv::Mat s = cv::Mat::zeros(size, CV_8UC1);
  for (int f = 0; f < c.F.rows(); ++f) {
    std::vector<cv::Point> tri;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2d p = c.lifted.camera.project(c.V.row(c.F(f, k)).transpose());
      tri.emplace_back(static_cast<int>(std::lround(p.x() * 16)), static_cast<int>(std::lround(p.y() * 16)));
    }
    cv::fillConvexPoly(s, tri, 255, cv::LINE_8, 4);
  }
  return s;
}

double iou(const cv::Mat& a, const cv::Mat& b) {
  const double i = cv::countNonZero(a & b), u = cv::countNonZero(a | b);
  return u > 0 ? i / u : 0;
}

TEST(CoarseShape, SyntheticQuadrupedEndToEnd) {
  const Footage footage = turning_footage();
  int reports = 0;
  double last = -1;
  bool monotone = true;
  Progress progress(
      [&](const std::string& phase, double fraction, const std::string&) {
        EXPECT_EQ(phase, "coarse");
        monotone = monotone && fraction >= last - 1e-12;
        last = fraction;
        ++reports;
      },
      std::make_shared<CancelToken>());
  const CoarseShape c = build_coarse_shape(footage, {}, progress);
  EXPECT_GT(reports, 3);
  EXPECT_TRUE(monotone);
  EXPECT_EQ(c.canonical_frame, 4) << c.canonical.reason;
  ASSERT_EQ(c.skeletons2d.size(), 8u);
  EXPECT_EQ(c.skeletons2d[4].num_endpoints(), 6);
  EXPECT_EQ(c.lifted.pairs.size(), 2u);
  ASSERT_FALSE(c.capsules.empty());
  EXPECT_EQ(c.capsules.back().group + 1, c.lifted.skeleton.size());  // a chain of cones per bone
  const MeshReport r = inspect_mesh(c.V, c.F);
  EXPECT_TRUE(r.watertight_manifold());
  EXPECT_NEAR(r.vertices, 2000, 300);
  // Part masks: every foreground pixel of the canonical frame belongs to a bone.
  ASSERT_EQ(c.canonical_parts.type(), CV_32SC1);
  double lo = 0, hi = 0;
  cv::minMaxLoc(c.canonical_parts, &lo, &hi, nullptr, nullptr, footage.masks[4] > 0);
  EXPECT_GE(lo, 1);
  EXPECT_LE(hi, c.lifted.skeleton.size());
  // The coarse mesh, before any fit, already covers most of the canonical silhouette.
  const double overlap = iou(mesh_silhouette(c, footage.working_size), footage.masks[4]);
  std::printf("[ coarse   ] synthetic quadruped: initial IoU %.3f\n", overlap);
  EXPECT_GT(overlap, 0.85) << overlap;
  for (const char* step : {"skeleton2d", "canonical", "lift", "mesh"}) EXPECT_EQ(c.seconds.count(step), 1u) << step;
  // The debug pictures draw.
  const cv::Mat overlay = draw_coarse_overlay(footage.frames[4], c.V, c.F, c.lifted, c.lifted.camera);
  EXPECT_EQ(overlay.size(), footage.working_size);
  EXPECT_GT(cv::norm(overlay, footage.frames[4], cv::NORM_L1), 0);
}

// A frame whose limbs pair with nothing (a body with two limbs of different sides,
// thicknesses and directions, the widest view) and the quadruped's side view, both side
// views (candidates): the wide frame wins the extent ratio (endpoints not counted), but its
// lift has no pairs, so the side view is lifted. When the side view is not a candidate,
// the wide frame stays.
TEST(CoarseShape, AFrameWithoutPairsFallsBackToAPairedSideView) {
  const cv::Size size(480, 300);
  Footage f;
  f.original_size = f.working_size = size;
  cv::Mat wide = cv::Mat::zeros(size, CV_8UC1);
  cv::line(wide, cv::Point(60, 150), cv::Point(420, 150), 255, 40);   // the body
  cv::line(wide, cv::Point(140, 150), cv::Point(70, 90), 255, 16);    // a limb up and back
  cv::line(wide, cv::Point(340, 150), cv::Point(420, 215), 255, 16);  // another down and forward
  cv::Mat wide_frame(size, CV_8UC3, cv::Scalar(128, 128, 128));
  wide_frame.setTo(cv::Scalar(60, 110, 170), wide);
  f.frames = {wide_frame, testing_shapes::quadruped_frame(size, 0, 0.75)};
  f.masks = {wide, testing_shapes::quadruped(size, 0, 0.75)};
  f.frame_names = {"wide", "side"};
  for (const auto& m : f.masks) f.bboxes.push_back(cv::boundingRect(m));
  CoarseOptions o;
  o.canonical.smoothing = 0;
  o.canonical.ratio_tolerance = 0.9;  // both frames are candidates
  o.canonical.max_endpoints = 0;      // the larger ratio wins among them
  const CoarseShape c = build_coarse_shape(f, o);
  ASSERT_EQ(c.canonical.candidates, (std::vector<int>{0, 1})) << c.canonical.reason;
  EXPECT_EQ(c.canonical_frame, 1) << c.canonical.reason;
  EXPECT_EQ(c.canonical.frame, 1);
  EXPECT_EQ(c.lifted.pairs.size(), 2u);
  EXPECT_NE(c.canonical.reason.find("pairs no limbs"), std::string::npos) << c.canonical.reason;
  double lo = 0;
  cv::minMaxLoc(c.canonical_parts, &lo, nullptr, nullptr, nullptr, f.masks[1] > 0);
  EXPECT_GE(lo, 1);  // the part masks are the lifted frame's
  // Without the fallback the wide frame stays, with every bone in one plane.
  o.canonical.paired_fallback = false;
  const CoarseShape plain = build_coarse_shape(f, o);
  EXPECT_EQ(plain.canonical_frame, 0);
  EXPECT_TRUE(plain.lifted.pairs.empty());
  // The widest frame alone a candidate: no side view pairs, and it stays.
  o.canonical.paired_fallback = true;
  o.canonical.ratio_tolerance = 0;
  const CoarseShape alone = build_coarse_shape(f, o);
  ASSERT_EQ(alone.canonical.candidates, std::vector<int>{0}) << alone.canonical.reason;
  EXPECT_EQ(alone.canonical_frame, 0);
  EXPECT_NE(alone.canonical.reason.find("nor does any other side view"), std::string::npos)
      << alone.canonical.reason;
  // A frame the user chose is kept even without pairs.
  o.canonical.paired_fallback = true;
  o.canonical.frame = 0;
  EXPECT_EQ(build_coarse_shape(f, o).canonical_frame, 0);
}

TEST(CoarseShape, ErrorsNameTheFrameAndCancelStops) {
  Footage footage = turning_footage();
  footage.masks[2] = cv::Mat::zeros(footage.working_size, CV_8UC1);
  try {
    build_coarse_shape(footage);
    FAIL() << "an empty mask must be an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 2"), std::string::npos) << e.what();
  }
  footage = turning_footage();
  footage.masks.pop_back();
  EXPECT_THROW(build_coarse_shape(footage), InputError);
  EXPECT_THROW(build_coarse_shape(Footage{}), InputError);
  auto token = std::make_shared<CancelToken>();
  token->cancel();
  EXPECT_THROW(build_coarse_shape(turning_footage(), {}, Progress({}, token)), Cancelled);
  CoarseOptions bad;
  bad.mesh.target_vertices = 1;
  EXPECT_THROW(build_coarse_shape(turning_footage(), bad), InputError);
}

// DAVIS masks at the working resolution (480 pixels on the long side), as load_footage
// gives them, without depending on the footage module's reading.
Footage davis_footage(const std::string& dir) {
  Footage f;
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir + "/masks")) names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  for (const auto& n : names) {
    cv::Mat frame = cv::imread(dir + "/frames/" + n + ".jpg", cv::IMREAD_COLOR);
    cv::Mat mask = cv::imread(dir + "/masks/" + n + ".png", cv::IMREAD_GRAYSCALE);
    if (frame.empty() || mask.empty()) continue;
    f.original_size = frame.size();
    const double s = 480.0 / std::max(frame.cols, frame.rows);
    f.scale = s;
    const cv::Size size(static_cast<int>(std::lround(frame.cols * s)), static_cast<int>(std::lround(frame.rows * s)));
    f.working_size = size;
    cv::resize(frame, frame, size, 0, 0, cv::INTER_AREA);
    cv::resize(mask, mask, size, 0, 0, cv::INTER_AREA);
    mask = mask > 127;
    f.frame_names.push_back(n);
    f.frames.push_back(frame);
    f.masks.push_back(mask);
    f.bboxes.push_back(cv::boundingRect(mask));
  }
  return f;
}

struct DavisCase {
  const char* sequence;
  int min_endpoints, max_endpoints;  // on the canonical frame
};

// The figures of the coarse phase on real footage. Set S3O_DEBUG_DIR to a folder to get
// the debug pictures there.
TEST(CoarseDavis, CanonicalFrameHasTheLimbs) {
  const std::string root = std::string(S3O_SHARED_DATA) + "/davis";
  if (!std::filesystem::exists(root)) GTEST_SKIP() << "no DAVIS data at " << root << "; skipping";
  const char* debug = std::getenv("S3O_DEBUG_DIR");
  // What the subjects show on a side view: four legs, head and tail (six), of which the
  // far legs may hide behind the near ones or, on the goat, under its hair.
  const std::vector<DavisCase> cases = {{"dog", 5, 7}, {"goat", 4, 7}, {"libby", 5, 7}};
  for (const auto& dc : cases) {
    const std::string dir = root + "/" + dc.sequence;
    if (!std::filesystem::exists(dir)) continue;
    const Footage footage = davis_footage(dir);
    ASSERT_GT(footage.num_frames(), 0);
    const auto t0 = std::chrono::steady_clock::now();
    const CoarseShape c = build_coarse_shape(footage);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const Skeleton2D& s = c.skeletons2d[c.canonical_frame];
    const MeshReport r = inspect_mesh(c.V, c.F);
    const double overlap = iou(mesh_silhouette(c, footage.working_size), footage.masks[c.canonical_frame]);
    std::printf("[ coarse   ] %s: canonical frame %d (%s), %d endpoints, %d junctions, %d bones, %d symmetric "
                "pairs, mesh %d vertices watertight %d, initial IoU %.3f, %.2f s (skeleton2d %.2f, lift %.3f, mesh %.2f)\n",
                dc.sequence, c.canonical_frame, c.canonical.reason.c_str(), s.num_endpoints(), s.num_junctions(),
                c.lifted.skeleton.size(), static_cast<int>(c.lifted.pairs.size()), r.vertices,
                r.watertight_manifold(), overlap, seconds, c.seconds.at("skeleton2d"), c.seconds.at("lift"),
                c.seconds.at("mesh"));
    EXPECT_GE(s.num_endpoints(), dc.min_endpoints) << dc.sequence;
    EXPECT_LE(s.num_endpoints(), dc.max_endpoints) << dc.sequence;
    EXPECT_FALSE(s.touches_border) << dc.sequence;
    EXPECT_GE(c.lifted.pairs.size(), 1u) << dc.sequence;
    EXPECT_TRUE(r.watertight_manifold()) << dc.sequence;
    // No frame of the sequence grows whiskers: one tree with at most a few endpoints more
    // than the six limbs.
    for (int t = 0; t < footage.num_frames(); ++t) {
      EXPECT_EQ(c.skeletons2d[t].edges.size() + 1, c.skeletons2d[t].nodes.size());
      EXPECT_LE(c.skeletons2d[t].num_endpoints(), 9) << dc.sequence << " frame " << t;
    }
    if (debug) {
      std::filesystem::create_directories(debug);
      const int k = c.canonical_frame;
      const std::string base = std::string(debug) + "/" + dc.sequence;
      cv::imwrite(base + "_skeleton2d.png",
                  draw_skeleton2d(footage.frames[k], s, part_labels(footage.masks[k], s),
                                  "frame " + std::to_string(k)));
      cv::imwrite(base + "_coarse_mesh.png", draw_coarse_overlay(footage.frames[k], c.V, c.F, c.lifted, c.lifted.camera));
    }
  }
}

}  // namespace
}  // namespace s3o
