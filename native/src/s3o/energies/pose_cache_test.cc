#include "s3o/energies/pose_cache.h"

#include <chrono>
#include <cstdio>
#include <memory>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s3o/articulation/skinning.h"
#include "s3o/articulation/test_skeletons.h"
#include "s3o/energies/dynamic_rigidity.h"
#include "s3o/energies/optical_flow.h"
#include "s3o/energies/posed_residual.h"
#include "s3o/energies/silhouette_coverage.h"
#include "s3o/energies/silhouette_outside.h"
#include "s3o/energies/test_gradients.h"

namespace s3o {
namespace {

struct Scene {
  Skeleton skeleton;
  Eigen::MatrixXd V, W;
  std::vector<VertexPosing> posing;
  RowMatrixX3d X;
  std::vector<FramePose> poses;
  std::shared_ptr<PoseCache> cache;
};

std::unique_ptr<Scene> make_scene(unsigned seed, int bones, int vertices, int frames) {
  std::mt19937 rng(seed);
  auto s = std::make_unique<Scene>();
  s->skeleton = testing::random_skeleton(bones, rng);
  s->V = 0.5 * testing::random_matrix(vertices, 3, rng);
  s->W = skinning_weights(s->V, gaussian_bones_from_skeleton(s->skeleton));
  s->posing = vertex_posings(s->skeleton, sparse_skin(s->W));
  s->X = s->V;
  for (int t = 0; t < frames; ++t) {
    s->poses.push_back(testing::random_pose(bones, rng, 0.4));
    s->poses.back().translation.z() += 3;  // well in front of the camera
  }
  std::vector<FramePose*> ptrs;
  for (auto& p : s->poses) ptrs.push_back(&p);
  s->cache = std::make_shared<PoseCache>(s->skeleton, ptrs);
  return s;
}

TEST(EnergiesPoseCache, KinematicsAndVertexJacobiansMatchTheReference) {
  auto s = make_scene(51, 10, 40, 1);
  const FrameKinematics& k = s->cache->frame(0);
  const std::vector<Eigen::Matrix4d> G = bone_transforms(s->skeleton, s->poses[0]);
  for (int b = 0; b < 10; ++b) EXPECT_LT((k.G[b] - G[b].topRows<3>()).norm(), 1e-12);
  const Eigen::MatrixXd P = pose_vertices(s->V, s->W, G);
  for (int n = 0; n < 40; ++n) {
    const VertexPosing& vp = s->posing[n];
    double X[3], dR[9 * 32], dx[9];
    pose_vertex(vp, k, s->X.data() + 3 * n, X, dR, dx);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(X[i], P(n, i), 1e-12);
    // Against autodiff through the templated kinematics.
    using J = ceres::Jet<double, 3>;
    for (int m = 0; m < vp.num_bones(); ++m) {
      std::vector<std::array<J, 3>> rot(vp.num_bones());
      std::vector<const J*> rp;
      for (int q = 0; q < vp.num_bones(); ++q) {
        for (int i = 0; i < 3; ++i)
          rot[q][i] = q == m ? J(s->poses[0].rotations(vp.bones()[q], i), i)
                             : J(s->poses[0].rotations(vp.bones()[q], i));
        rp.push_back(rot[q].data());
      }
      J t[3], x[3], y[3];
      for (int i = 0; i < 3; ++i) t[i] = J(s->poses[0].translation[i]), x[i] = J(s->X(n, i));
      vp(t, rp.data(), x, y);
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(dR[9 * m + 3 * r + c], y[r].v[c], 1e-10);
    }
  }
}

// Values and Jacobians of a cached residual equal the autodiff one's, block for block, and
// match central differences (the cache updated at every probe).
template <class Term>
void expect_same(const Term& term, Scene& s, const std::array<CachedPoint, Term::kNumPoints>& cp,
                 double* focal) {
  std::array<PosedPoint, Term::kNumPoints> pp;
  for (int k = 0; k < Term::kNumPoints; ++k)
    pp[k] = PosedPoint{cp[k].posing, s.poses[cp[k].frame].translation_block(),
                       s.poses[cp[k].frame].rotations.data(), cp[k].vertex};
  ResidualBlock ref = make_posed_residual(term, pp, focal);
  ResidualBlock fast = make_cached_residual(term, s.cache, cp, focal);
  ASSERT_EQ(ref.parameters, fast.parameters);
  const int R = Term::kNumResiduals;
  std::vector<std::vector<double>> Jr, Jf;
  std::vector<double*> pr, pf;
  for (int size : ref.cost->parameter_block_sizes()) {
    Jr.emplace_back(R * size);
    Jf.emplace_back(R * size);
  }
  for (size_t b = 0; b < Jr.size(); ++b) pr.push_back(Jr[b].data()), pf.push_back(Jf[b].data());
  std::vector<double> rr(R), rf(R);
  ASSERT_TRUE(ref.cost->Evaluate(ref.parameters.data(), rr.data(), pr.data()));
  ASSERT_TRUE(fast.cost->Evaluate(fast.parameters.data(), rf.data(), pf.data()));
  for (int j = 0; j < R; ++j) EXPECT_NEAR(rr[j], rf[j], 1e-9 * std::max(1.0, std::abs(rr[j])));
  for (size_t b = 0; b < Jr.size(); ++b)
    for (size_t i = 0; i < Jr[b].size(); ++i)
      EXPECT_NEAR(Jr[b][i], Jf[b][i], 1e-8 * std::max(1.0, std::abs(Jr[b][i]))) << b << " " << i;
  EXPECT_TRUE(testing::jacobians_match_central_differences(*fast.cost, fast.parameters, 1e-4,
                                                           [&] { s.cache->update(); }));
}

TEST(EnergiesPoseCache, CachedResidualsEqualTheAutodiffOnes) {
  auto s = make_scene(52, 12, 30, 2);
  const PinholeCamera camera = PinholeCamera::from_focal(300, 320, 240);
  double focal = camera.fx;
  const FocalProjection projection = FocalProjection::from_camera(camera);
  cv::Mat mask = cv::Mat::zeros(240, 320, CV_8UC1);
  cv::circle(mask, cv::Point(150, 110), 25, 255, cv::FILLED);
  auto field = std::make_shared<DistanceField>(mask);
  cv::Mat flow(240, 320, CV_32FC2);
  for (int j = 0; j < 240; ++j)
    for (int i = 0; i < 320; ++i)
      flow.at<cv::Vec2f>(j, i) = cv::Vec2f(3 * std::sin(0.03 * i), std::cos(0.05 * j));
  auto flow_ptr = std::make_shared<cv::Mat>(flow);
  for (int n = 0; n < 30; n += 6) {
    double* x = s->X.data() + 3 * n;
    double* y = s->X.data() + 3 * (n + 1);
    expect_same(SilhouetteOutsideTerm{field, projection, 1.5}, *s, {CachedPoint{0, &s->posing[n], x}},
                &focal);
    expect_same(SilhouetteCoverageTerm{Eigen::Vector2d(100.5, 90.5), Eigen::Vector2d(0.6, 0.8),
                                       projection, 1.0, 0.1},
                *s, {CachedPoint{1, &s->posing[n], x}}, &focal);
    expect_same(OpticalFlowTerm{flow_ptr, projection, 1.0}, *s,
                {CachedPoint{0, &s->posing[n], x}, CachedPoint{1, &s->posing[n], x}}, &focal);
    DynamicRigidityTerm rigidity;
    rigidity.coefficient = 4;
    expect_same(rigidity, *s,
                {CachedPoint{0, &s->posing[n], x}, CachedPoint{0, &s->posing[n + 1], y},
                 CachedPoint{1, &s->posing[n], x}, CachedPoint{1, &s->posing[n + 1], y}},
                nullptr);
  }
  EXPECT_THROW(make_cached_residual(DynamicRigidityTerm{}, s->cache,
                                    {CachedPoint{5, &s->posing[0], s->X.data()}, CachedPoint{},
                                     CachedPoint{}, CachedPoint{}},
                                    nullptr),
               InputError);
}

TEST(EnergiesBenchmark, CachedAgainstAutodiffPosedResiduals) {
  auto s = make_scene(53, 24, 200, 2);
  DynamicRigidityTerm rigidity;
  std::vector<ResidualBlock> ref, fast;
  for (int n = 0; n + 1 < 200; ++n) {
    double* x = s->X.data() + 3 * n;
    double* y = s->X.data() + 3 * (n + 1);
    const std::array<CachedPoint, 4> cp = {
        CachedPoint{0, &s->posing[n], x}, CachedPoint{0, &s->posing[n + 1], y},
        CachedPoint{1, &s->posing[n], x}, CachedPoint{1, &s->posing[n + 1], y}};
    std::array<PosedPoint, 4> pp;
    for (int k = 0; k < 4; ++k)
      pp[k] = PosedPoint{cp[k].posing, s->poses[cp[k].frame].translation_block(),
                         s->poses[cp[k].frame].rotations.data(), cp[k].vertex};
    ref.push_back(make_posed_residual(rigidity, pp, nullptr));
    fast.push_back(make_cached_residual(rigidity, s->cache, cp, nullptr));
  }
  auto time_us = [](std::vector<ResidualBlock>& blocks) {
    std::vector<double> J(64 * 3), r(1);
    const auto t0 = std::chrono::steady_clock::now();
    int evaluations = 0;
    for (int rep = 0; rep < 5; ++rep)
      for (ResidualBlock& blk : blocks) {
        std::vector<double*> jp(blk.parameters.size());
        std::vector<std::vector<double>> jac(blk.parameters.size(), std::vector<double>(3));
        for (size_t b = 0; b < jp.size(); ++b) jp[b] = jac[b].data();
        blk.cost->Evaluate(blk.parameters.data(), r.data(), jp.data());
        ++evaluations;
      }
    return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0)
               .count() /
           evaluations;
  };
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 100; ++k) s->cache->update();
  const double update_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / 100;
  const double us_ref = time_us(ref), us_fast = time_us(fast);
  std::printf("[bench] rigidity residual with Jacobians, 24 bones: autodiff %.2f us, cached %.2f us\n",
              us_ref, us_fast);
  std::printf("[bench] PoseCache::update: %.2f us per frame of 24 bones\n", update_us / 2);
  EXPECT_GT(us_ref, 0.0);
}

}  // namespace
}  // namespace s3o
