// Camera, silhouette rasteriser, outline vertices and the Embree ray casting.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/render/camera.h"
#include "s3o/render/ray_scene.h"
#include "s3o/render/silhouette.h"
#include "s3o/render/test_meshes.h"

namespace s3o {
namespace {

using testing::cube;
using testing::uv_sphere;

const PinholeCamera kCamera = PinholeCamera::from_focal(400, 480, 270);

TEST(RenderCamera, ProjectionUsesTheCornerConvention) {
  Eigen::Vector2d uv;
  ASSERT_TRUE(project(kCamera, Eigen::Vector3d(0, 0, 3), &uv));
  EXPECT_DOUBLE_EQ(uv.x(), 240);  // the image centre: the corner between pixels 239 and 240
  EXPECT_DOUBLE_EQ(uv.y(), 135);
  ASSERT_TRUE(project(kCamera, Eigen::Vector3d(0.5, -0.25, 2), &uv));
  EXPECT_DOUBLE_EQ(uv.x(), 240 + 100);  // x right
  EXPECT_DOUBLE_EQ(uv.y(), 135 - 50);   // y down
  EXPECT_FALSE(project(kCamera, Eigen::Vector3d(0, 0, -1), &uv));
  EXPECT_FALSE(project(kCamera, Eigen::Vector3d(0, 0, 0), &uv));
  EXPECT_FALSE(project(kCamera, Eigen::Vector3d(std::nan(""), 0, 1), &uv));

  Eigen::MatrixXd V(3, 3);
  V << 0, 0, 1, 1, 1, -2, 0, 0, 0;
  std::vector<uint8_t> in_front;
  const Eigen::MatrixXd P = project_vertices(kCamera, V, &in_front);
  EXPECT_TRUE(P.allFinite());
  EXPECT_EQ(in_front, (std::vector<uint8_t>{1, 0, 0}));
  EXPECT_DOUBLE_EQ(P(1, 0), -1);

  // Working pixels -> original pixels: a pure scale in the corner convention.
  const Eigen::Matrix3f K = bundle_intrinsics(kCamera, 0.5);
  EXPECT_FLOAT_EQ(K(0, 0), 800);
  EXPECT_FLOAT_EQ(K(0, 2), 480);
  EXPECT_FLOAT_EQ(K(1, 2), 270);
  PinholeCamera bad = kCamera;
  bad.fx = 0;
  EXPECT_THROW(bad.Check(), InputError);
}

TEST(RenderSilhouette, PixelCentresDecideCoverage) {
  // A square from u = 10 to 20 and v = 30 to 40 exactly covers pixels 10..19 x 30..39.
  const double z = 2;
  auto back = [&](double u, double v) {
    return Eigen::RowVector3d((u - kCamera.cx) * z / kCamera.fx, (v - kCamera.cy) * z / kCamera.fy,
                              z);
  };
  Eigen::MatrixXd V(4, 3);
  V.row(0) = back(10, 30);
  V.row(1) = back(20, 30);
  V.row(2) = back(20, 40);
  V.row(3) = back(10, 40);
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  const cv::Mat s = render_silhouette(V, F, kCamera);
  ASSERT_EQ(s.size(), cv::Size(480, 270));
  EXPECT_EQ(cv::countNonZero(s), 100);
  EXPECT_EQ(cv::countNonZero(s(cv::Rect(10, 30, 10, 10))), 100);
  // Shifting by 0.49 px keeps the same pixel centres inside.
  for (int k = 0; k < 4; ++k) V.row(k) = back(10.49 + (k == 1 || k == 2) * 10, 30.49 + (k >= 2) * 10);
  EXPECT_EQ(cv::countNonZero(render_silhouette(V, F, kCamera)), 100);
}

TEST(RenderSilhouette, RandomTrianglesCoverExactlyTheCentresInside) {
  // Brute force: a pixel is covered when its centre is inside or on the projected triangle.
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u(-20, 500), v(-20, 290), z(1.5, 4);
  const PinholeCamera cam = kCamera;
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    Eigen::MatrixXd V(3, 3);
    Eigen::Vector2d p[3];
    for (int k = 0; k < 3; ++k) {
      p[k] = Eigen::Vector2d(u(rng), v(rng));
      if (trial % 4 == 0) p[k] = p[0] + Eigen::Vector2d(u(rng), v(rng)) * 0.02;  // small ones
      const double d = z(rng);
      V.row(k) << (p[k].x() - cam.cx) * d / cam.fx, (p[k].y() - cam.cy) * d / cam.fy, d;
      Eigen::Vector2d q;
      project(cam, V.row(k).transpose(), &q);
      p[k] = q;
    }
    Eigen::MatrixXi F(1, 3);
    F << 0, 1, 2;
    const cv::Mat s = render_silhouette(V, F, cam);
    const double area2 = (p[1] - p[0]).x() * (p[2] - p[0]).y() - (p[2] - p[0]).x() * (p[1] - p[0]).y();
    for (int j = 0; j < cam.height; ++j)
      for (int i = 0; i < cam.width; ++i) {
        const Eigen::Vector2d c(i + 0.5, j + 0.5);
        double e[3];
        for (int k = 0; k < 3; ++k) {
          const Eigen::Vector2d a = p[k], b = p[(k + 1) % 3];
          e[k] = ((b - a).x() * (c - a).y() - (c - a).x() * (b - a).y()) * (area2 > 0 ? 1 : -1);
        }
        const double m = std::min({e[0], e[1], e[2]});
        if (std::abs(m) < 1e-6) continue;  // a centre on an edge: either answer is fine
        EXPECT_EQ(s.at<uint8_t>(j, i) != 0, m > 0) << "trial " << trial << " pixel " << i << "," << j;
        ++checked;
      }
  }
  EXPECT_GT(checked, 100000);
}

TEST(RenderSilhouette, SphereAndCubeMatchTheirAnalyticAreas) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  const double R = 0.5, d = 4;
  uv_sphere(48, 96, R, Eigen::Vector3d(0, 0, d), &V, &F);
  ASSERT_GT(testing::signed_volume6(V, F), 0);
  const cv::Mat s = render_silhouette(V, F, kCamera);
  // The cone of rays tangent to a sphere on the optical axis: a disc of radius f R / sqrt(d^2 - R^2).
  const double r = kCamera.fx * R / std::sqrt(d * d - R * R);
  const double area = M_PI * r * r;
  EXPECT_NEAR(cv::countNonZero(s), area, 0.5 * 2 * M_PI * r) << "r = " << r;
  EXPECT_NEAR(cv::countNonZero(s), area, 0.01 * area);

  // A cube seen face-on: its front face (nearest, largest) is the silhouette.
  const double side = 1, zc = 5;
  cube(side, Eigen::Vector3d(0, 0, zc), &V, &F);
  ASSERT_GT(testing::signed_volume6(V, F), 0);
  const double a = kCamera.fx * side / (zc - side / 2);
  EXPECT_NEAR(cv::countNonZero(render_silhouette(V, F, kCamera)), a * a, 2 * a);
}

TEST(RenderSilhouette, DegenerateMeshesAreGuarded) {
  Eigen::MatrixXd V(3, 3);
  V << 0, 0, 2, 0.1, 0, 2, 0.2, 0, 2;  // collinear: zero area
  Eigen::MatrixXi F(1, 3);
  F << 0, 1, 2;
  EXPECT_EQ(cv::countNonZero(render_silhouette(V, F, kCamera)), 0);
  // Empty mesh: an empty silhouette.
  EXPECT_EQ(cv::countNonZero(render_silhouette(Eigen::MatrixXd(0, 3), Eigen::MatrixXi(0, 3),
                                               kCamera)),
            0);
  // A triangle crossing the camera plane renders its part in front, without overflow.
  V << -1, -1, -1, 1, -1, 3, 0, 1, 3;
  const cv::Mat s = render_silhouette(V, F, kCamera);
  EXPECT_GT(cv::countNonZero(s), 0);
  // Entirely behind: nothing.
  V.col(2).setConstant(-2);
  EXPECT_EQ(cv::countNonZero(render_silhouette(V, F, kCamera)), 0);
  F << 0, 1, 3;
  EXPECT_THROW(render_silhouette(V, F, kCamera), InputError);
  V(0, 0) = std::nan("");
  F << 0, 1, 2;
  EXPECT_THROW(render_silhouette(V, F, kCamera), InputError);
}

TEST(RenderOutline, OutlineVerticesLieOnTheSilhouetteBoundary) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  const double R = 0.5, d = 4;
  uv_sphere(24, 48, R, Eigen::Vector3d(0, 0, d), &V, &F);
  const std::vector<int> outline = outline_vertices(V, F, kCamera);
  ASSERT_GE(outline.size(), 40u);
  const double r = kCamera.fx * R / std::sqrt(d * d - R * R);
  for (int n : outline) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(project(kCamera, V.row(n).transpose(), &uv));
    EXPECT_NEAR((uv - Eigen::Vector2d(kCamera.cx, kCamera.cy)).norm(), r, 2.0);
  }
  // A small sphere hidden behind a big one contributes no outline vertex.
  Eigen::MatrixXd V2;
  Eigen::MatrixXi F2;
  uv_sphere(12, 24, 0.2, Eigen::Vector3d(0, 0, 6), &V2, &F2);
  Eigen::MatrixXd VV(V.rows() + V2.rows(), 3);
  VV << V, V2;
  Eigen::MatrixXi FF(F.rows() + F2.rows(), 3);
  FF << F, (F2.array() + static_cast<int>(V.rows())).matrix();
  const std::vector<int> both = outline_vertices(VV, FF, kCamera);
  for (int n : both) EXPECT_LT(n, V.rows());
  EXPECT_EQ(both.size(), outline.size());
}

TEST(RenderRayScene, SphereVisibilityIsTheNearHalf) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  const Eigen::Vector3d c(0.2, -0.1, 4);
  const double R = 0.5;
  uv_sphere(24, 48, R, c, &V, &F);
  const std::vector<uint8_t> vis = vertex_visibility(V, F, kCamera);
  int checked = 0;
  for (int n = 0; n < V.rows(); ++n) {
    const Eigen::Vector3d p = V.row(n).transpose();
    // Seen from the origin, p faces the camera when its outward normal points at it.
    const double facing = (p - c).normalized().dot((-p).normalized());
    if (facing > 0.05) {
      EXPECT_EQ(vis[n], 1) << n;
      ++checked;
    } else if (facing < -0.05) {
      EXPECT_EQ(vis[n], 0) << n;
      ++checked;
    }
  }
  EXPECT_GT(checked, V.rows() * 8 / 10);
  // Near half (towards the camera) visible, far half hidden.
  EXPECT_EQ(vis[V.rows() - 1], 1);  // the pole at c - R z, nearest the camera
  EXPECT_EQ(vis[0], 0);             // the far pole
}

TEST(RenderRayScene, DepthRenderMatchesTheSilhouetteAndTheSphere) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  const double R = 0.5, d = 4;
  uv_sphere(32, 64, R, Eigen::Vector3d(0, 0, d), &V, &F);
  const RayScene scene(V, F);
  EXPECT_NEAR(scene.extent(), 2 * R * std::sqrt(3.0), 0.05);
  const DepthRender r = render_depth(scene, kCamera);
  // The centre ray hits the near pole region at depth d - R.
  EXPECT_NEAR(r.depth.at<float>(135, 240), d - R, 0.01);
  const int f = r.face.at<int>(135, 240);
  ASSERT_GE(f, 0);
  const cv::Vec3f b = r.barycentric.at<cv::Vec3f>(135, 240);
  EXPECT_NEAR(b[0] + b[1] + b[2], 1.0, 1e-5);
  // The hit point from the barycentrics is on the ray through the pixel centre.
  Eigen::Vector3d hit = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) hit += b[k] * V.row(F(f, k)).transpose();
  Eigen::Vector2d uv;
  ASSERT_TRUE(project(kCamera, hit, &uv));
  EXPECT_NEAR(uv.x(), 240.5, 1e-3);
  EXPECT_NEAR(uv.y(), 135.5, 1e-3);
  EXPECT_EQ(r.face.at<int>(0, 0), -1);
  EXPECT_EQ(r.depth.at<float>(0, 0), 0.f);
  // Ray-cast coverage and the rasteriser agree up to boundary pixels.
  const cv::Mat sil = render_silhouette(V, F, kCamera);
  cv::Mat diff;
  cv::bitwise_xor(sil, r.face >= 0, diff);
  EXPECT_LE(cv::countNonZero(diff), 10);
}

TEST(RenderRayScene, DegenerateScenesAreGuarded) {
  // Empty mesh: nothing is hit, visibility of no vertices is empty.
  const RayScene empty(Eigen::MatrixXd(0, 3), Eigen::MatrixXi(0, 3));
  EXPECT_TRUE(vertex_visibility(empty, kCamera).empty());
  EXPECT_EQ(render_depth(empty, kCamera).face.at<int>(10, 10), -1);
  // Vertices without faces are all visible (nothing occludes), except behind the camera.
  Eigen::MatrixXd V(2, 3);
  V << 0, 0, 2, 0, 0, -2;
  const std::vector<uint8_t> vis = vertex_visibility(V, Eigen::MatrixXi(0, 3), kCamera);
  EXPECT_EQ(vis, (std::vector<uint8_t>{1, 0}));
  // Zero-area faces never occlude.
  Eigen::MatrixXd V3(4, 3);
  V3 << 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 3;
  Eigen::MatrixXi F3(1, 3);
  F3 << 0, 1, 2;
  EXPECT_EQ(vertex_visibility(V3, F3, kCamera)[3], 1);
  F3 << 0, 1, 4;
  EXPECT_THROW(RayScene(V3, F3), InputError);
  VisibilityOptions o;
  o.tolerance = -1;
  EXPECT_THROW(o.Check(), InputError);
}

// Speed of the silhouette rasteriser and of the visibility test on a ~2,000-vertex mesh at
// 480 x 270 (printed, never asserted; scripts/bench records the figures).
TEST(RenderBenchmark, SilhouetteAndVisibilityOn2000Vertices) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  uv_sphere(32, 63, 0.6, Eigen::Vector3d(0.1, 0, 3), &V, &F);  // 1,955 vertices, 3,906 faces
  const int reps = 200;
  cv::Mat sil;
  auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < reps; ++k) render_silhouette(V, F, kCamera, &sil);
  auto t1 = std::chrono::steady_clock::now();
  size_t visible = 0;
  for (int k = 0; k < reps / 4; ++k) {
    const std::vector<uint8_t> vis = vertex_visibility(V, F, kCamera);
    visible += std::count(vis.begin(), vis.end(), 1);
  }
  auto t2 = std::chrono::steady_clock::now();
  for (int k = 0; k < reps / 4; ++k) outline_vertices(V, F, kCamera, sil);
  auto t3 = std::chrono::steady_clock::now();
  for (int k = 0; k < reps / 4; ++k) RayScene built(V, F);
  auto t3a = std::chrono::steady_clock::now();
  const auto device = std::make_shared<const RayDevice>();
  for (int k = 0; k < reps / 4; ++k) RayScene built(V, F, device);
  auto t3b = std::chrono::steady_clock::now();
  const RayScene scene(V, F);
  for (int k = 0; k < reps / 4; ++k) visible += vertex_visibility(scene, kCamera).size();
  auto t4 = std::chrono::steady_clock::now();
  const DepthRender depth = render_depth(scene, kCamera);
  auto t5 = std::chrono::steady_clock::now();
  auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  std::printf("[bench] mesh %d vertices %d faces, 480x270, %d silhouette pixels\n",
              static_cast<int>(V.rows()), static_cast<int>(F.rows()), cv::countNonZero(sil));
  std::printf("[bench] render_silhouette: %.3f ms per call\n", ms(t0, t1) / reps);
  std::printf("[bench] vertex_visibility (scene build + rays): %.3f ms per call\n",
              ms(t1, t2) / (reps / 4));
  std::printf("[bench]   RayScene build: %.3f ms with its own device, %.3f ms sharing one;"
              " visibility rays: %.3f ms\n",
              ms(t3, t3a) / (reps / 4), ms(t3a, t3b) / (reps / 4), ms(t3b, t4) / (reps / 4));
  std::printf("[bench] outline_vertices (given the silhouette): %.3f ms per call\n",
              ms(t2, t3) / (reps / 4));
  std::printf("[bench] render_depth: %.3f ms per call\n", ms(t4, t5));
  EXPECT_GT(visible, 0u);
  EXPECT_GT(cv::countNonZero(depth.face >= 0), 0);
}

}  // namespace
}  // namespace s3o
