// The pieces together: a few ICP rounds of both silhouette terms, solved with Ceres,
// recover a bent limb from its mask (what the fine phase's controller will do at scale).
#include <memory>

#include <ceres/ceres.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s3o/articulation/skinning.h"
#include "s3o/articulation/test_skeletons.h"
#include "s3o/energies/pose_cache.h"
#include "s3o/energies/posed_residual.h"
#include "s3o/energies/silhouette_coverage.h"
#include "s3o/energies/silhouette_outside.h"
#include "s3o/render/silhouette.h"
#include "s3o/render/test_meshes.h"

namespace s3o {
namespace {

double iou(const cv::Mat& a, const cv::Mat& b) {
  const double inter = cv::countNonZero(a & b), uni = cv::countNonZero(a | b);
  return uni > 0 ? inter / uni : 0;
}

// cached: the fast path (PoseCache as the problem's evaluation callback) instead of the
// autodiff reference.
void fit_bent_limb(bool cached) {
  const Skeleton s = testing::chain_skeleton(2, 0.25);
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  testing::uv_sphere(12, 24, 0.3, Eigen::Vector3d(1, 0, 0), &V, &F);
  V.col(0) = (V.col(0).array() - 1) * 3.3 + 1;  // a capsule-like body along the chain
  const Eigen::MatrixXd W = skinning_weights(V, gaussian_bones_from_skeleton(s));
  const std::vector<VertexPosing> posing = vertex_posings(s, sparse_skin(W));
  const PinholeCamera camera = PinholeCamera::from_focal(250, 240, 160);

  FramePose truth(2);
  truth.translation << -1, 0, 4;
  truth.rotations.row(1) << 0, 0, 0.6;  // the second bone bends about its joint
  const cv::Mat mask = render_silhouette(pose_vertices(V, W, bone_transforms(s, truth)), F, camera);
  auto field = std::make_shared<DistanceField>(mask);

  FramePose pose(2);
  pose.translation = truth.translation;
  RowMatrixX3d X = V;
  double focal = camera.fx;
  const FocalProjection projection = FocalProjection::from_camera(camera);
  auto posed_silhouette = [&]() {
    return render_silhouette(pose_vertices(V, W, bone_transforms(s, pose)), F, camera);
  };
  const double before = iou(posed_silhouette(), mask);
  for (int round = 0; round < 6; ++round) {
    const Eigen::MatrixXd P = pose_vertices(V, W, bone_transforms(s, pose));
    const cv::Mat sil = render_silhouette(P, F, camera);
    const std::vector<int> outline = outline_vertices(P, F, camera, sil);
    std::vector<uint8_t> in_front;
    const Eigen::MatrixXd uv = project_vertices(camera, P, &in_front);
    auto cache = std::make_shared<PoseCache>(s, std::vector<FramePose*>{&pose});
    ceres::Problem::Options problem_options;
    if (cached) problem_options.evaluation_callback = cache.get();
    ceres::Problem problem(problem_options);
    auto add = [&](const auto& term, int n) {
      if (cached)
        make_cached_residual(term, cache, {CachedPoint{0, &posing[n], X.data() + 3 * n}}, &focal)
            .add_to(&problem);
      else
        make_posed_residual(term, {PosedPoint{&posing[n], pose.translation_block(),
                                              pose.rotations.data(), X.data() + 3 * n}},
                            &focal)
            .add_to(&problem);
    };
    for (int n : silhouette_outside_vertices(outline, in_front, {}))
      add(SilhouetteOutsideTerm{field, projection, 1.0}, n);
    for (const CoverageMatch& m : coverage_correspondences(*field, mask, sil, uv, outline))
      add(SilhouetteCoverageTerm{m.target, m.normal, projection, 0.5}, m.vertex);
    if (problem.NumResidualBlocks() == 0) break;
    // Only the bend moves: root, shape and focal length are known here.
    problem.SetParameterBlockConstant(&focal);
    problem.SetParameterBlockConstant(pose.translation_block());
    problem.SetParameterBlockConstant(pose.rotation_block(0));
    for (int n = 0; n < X.rows(); ++n)
      if (problem.HasParameterBlock(X.data() + 3 * n))
        problem.SetParameterBlockConstant(X.data() + 3 * n);
    ceres::Solver::Options options;
    options.max_num_iterations = 10;
    options.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    ASSERT_NE(summary.termination_type, ceres::FAILURE) << summary.BriefReport();
  }
  const double after = iou(posed_silhouette(), mask);
  EXPECT_LT(before, 0.9);
  EXPECT_GT(after, 0.98) << "IoU " << before << " -> " << after;
  EXPECT_NEAR(pose.rotations(1, 2), 0.6, 0.02);
}

TEST(EnergiesFit, SilhouetteTermsRecoverABentLimb) { fit_bent_limb(false); }
TEST(EnergiesFit, SilhouetteTermsRecoverABentLimbOnTheCachedPath) { fit_bent_limb(true); }

}  // namespace
}  // namespace s3o
