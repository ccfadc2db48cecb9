#include "s3o/coarse/coarse_fit.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "s3o/core/error.h"
#include "s3o/fine/test_scenes.h"
#include "s3o/render/ray_scene.h"
#include "s3o/render/silhouette.h"

namespace s3o {
namespace {

using testing::model_iou;
using testing::quadruped_model;
using testing::render_footage;

// One thread, four shape rounds, no root-only rounds: the fit the held-quantity tests run.
CoarseFitOptions held_fit_options() {
  CoarseFitOptions options;
  options.threads = 1;
  options.rounds = 4;
  options.root_rounds = 0;
  return options;
}

// The truth: the quadruped seen from a slightly turned camera; the start: the camera
// guess's pose, a shape 12 % too small and a focal length 15 % off.
TEST(CoarseFit, RecoversAPerturbedPoseAndScale) {
  ArticulatedModel truth = quadruped_model(5);
  truth.canonical_frame = 2;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.12, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                               Eigen::AngleAxisd(0.06, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (auto& pose : truth.poses) {
    const Eigen::Matrix3d R =
        turn * Eigen::AngleAxisd(pose.rotations.row(0).norm(), pose.rotations.row(0).normalized().transpose())
                   .toRotationMatrix();
    pose = root_pose(R, pose.translation + Eigen::Vector3d(0.03, -0.02, 0), truth.skeleton.size());
  }
  const Footage footage = render_footage(truth);

  ArticulatedModel start = truth;
  for (auto& pose : start.poses) pose = quadruped_model(1).poses[0];
  const Eigen::RowVector3d centre = start.vertices.colwise().mean();
  start.vertices = ((start.vertices.rowwise() - centre) * 0.88).rowwise() + centre;
  start.camera.fx *= 1.15;
  start.camera.fy *= 1.15;
  const double before = model_iou(start, footage, 2);

  CoarseFitOptions options;
  options.hold_canonical_view = false;  // the canonical frame's root must move to the turned camera
  options.threads = 2;
  int reports = 0;
  Progress progress([&](const std::string& phase, double, const std::string&) {
    EXPECT_EQ(phase, "coarse");
    ++reports;
  }, std::make_shared<CancelToken>());
  const ArticulatedModel fitted = fit_coarse_model(start, footage, Flow{}, options, progress);
  const double after = model_iou(fitted, footage, 2);
  EXPECT_LT(before, 0.8);
  EXPECT_GE(after, 0.95) << "IoU " << before << " -> " << after;
  EXPECT_GT(reports, 2);
  // Every frame has a pose that sits on its mask.
  for (int t = 0; t < 5; ++t) EXPECT_GE(model_iou(fitted, footage, t), 0.9) << "frame " << t;
  EXPECT_NO_THROW(fitted.Check());
}

// hold_canonical_view (the default): the canonical frame is the side view the lift set up,
// so its root pose stays exactly the camera guess's while the shape, the focal length and
// the neighbours' poses still fit the silhouettes; without it the root pose is solved for.
TEST(CoarseFit, HoldsTheCanonicalSideView) {
  const ArticulatedModel truth = quadruped_model(5);
  const Footage footage = render_footage(truth);
  ArticulatedModel start = truth;
  start.canonical_frame = 2;
  for (auto& pose : start.poses) pose = truth.poses[2];
  const Eigen::RowVector3d centre = start.vertices.colwise().mean();
  start.vertices = ((start.vertices.rowwise() - centre) * 0.9).rowwise() + centre;
  const double before = model_iou(start, footage, 2);
  CoarseFitOptions options = held_fit_options();
  ASSERT_TRUE(options.hold_canonical_view);
  const ArticulatedModel held = fit_coarse_model(start, footage, Flow{}, options);
  EXPECT_EQ(held.poses[2].rotations.row(0), start.poses[2].rotations.row(0));
  EXPECT_EQ(held.poses[2].translation, start.poses[2].translation);
  const double after = model_iou(held, footage, 2);
  EXPECT_GE(after, 0.93) << "IoU " << before << " -> " << after;
  EXPECT_GT(after, before + 0.03);
  // The neighbours still move.
  EXPECT_GT((held.poses[1].rotations - start.poses[1].rotations).norm() +
                (held.poses[1].translation - start.poses[1].translation).norm(),
            1e-6);
  options.hold_canonical_view = false;
  const ArticulatedModel free = fit_coarse_model(start, footage, Flow{}, options);
  EXPECT_GT((free.poses[2].rotations.row(0) - start.poses[2].rotations.row(0)).norm() +
                (free.poses[2].translation - start.poses[2].translation).norm(),
            1e-6);
}

// The fraction of the visible vertices dominated by a bone with a part region that
// project into that region.
double part_agreement(const ArticulatedModel& m, const cv::Mat& labels, const std::vector<int>& bone_part) {
  const Eigen::MatrixXd P = posed_vertices(m, m.canonical_frame);
  const std::vector<uint8_t> visible = vertex_visibility(P, m.faces, m.camera);
  const Eigen::MatrixXd uv = project_vertices(m.camera, P);
  const std::vector<int> dominant = dominant_bones(m.weights);
  int inside = 0, total = 0;
  for (int n = 0; n < P.rows(); ++n) {
    if (!visible[n] || bone_part[dominant[n]] <= 0) continue;
    const int u = static_cast<int>(uv(n, 0)), v = static_cast<int>(uv(n, 1));
    if (u < 0 || v < 0 || u >= labels.cols || v >= labels.rows) continue;
    ++total;
    // Within a pixel of the region: the label image is the part's pixels, the vertex may
    // sit on its edge.
    bool hit = false;
    for (int dv = -1; dv <= 1; ++dv)
      for (int du = -1; du <= 1; ++du) {
        const int x = std::clamp(u + du, 0, labels.cols - 1), y = std::clamp(v + dv, 0, labels.rows - 1);
        hit = hit || labels.at<int>(y, x) == bone_part[dominant[n]];
      }
    inside += hit;
  }
  return total > 0 ? static_cast<double>(inside) / total : 0.0;
}

// The drawn quadruped's part regions (nearest 2D skeleton edge) against the model's skin
// (nearest Gaussian bone), which disagree near the joints: with the part silhouettes, more
// of each bone's vertices land in its region.
TEST(CoarseFit, PartSilhouettesPullBonesIntoTheirRegions) {
  const CoarseShape& shape = testing::quadruped_shape();
  ArticulatedModel model = quadruped_model(1);
  CoarseFitOptions options;
  use_coarse_parts(shape, &options);
  options.rounds = 4;
  options.threads = 1;
  ASSERT_EQ(static_cast<int>(options.bone_part.size()), model.skeleton.size());
  const Footage footage = render_footage(model);
  CoarseFitOptions without = options;
  without.part_labels = cv::Mat();
  const ArticulatedModel with_parts = fit_coarse_model(model, footage, Flow{}, options);
  const ArticulatedModel no_parts = fit_coarse_model(model, footage, Flow{}, without);
  const double a = part_agreement(with_parts, options.part_labels, options.bone_part);
  const double b = part_agreement(no_parts, options.part_labels, options.bone_part);
  std::printf("part agreement %.3f with, %.3f without\n", a, b);
  EXPECT_GT(a, b + 0.03);
  EXPECT_GT(a, 0.7);
  EXPECT_GE(model_iou(with_parts, footage, 0), 0.93);
  // Bad part options are clear errors.
  CoarseFitOptions bad = options;
  bad.bone_part.pop_back();
  EXPECT_THROW(fit_coarse_model(model, footage, Flow{}, bad), InputError);
}

// The truth's leg stands beside its bone, so the fit moves the leg's vertices off the bone:
// the fitted shape's skin (from the Gaussian bones carried with their vertices) keeps them
// on the leg's bone, where the bones' own Gaussians hand them to other bones.
TEST(CoarseFit, SkinFollowsTheVerticesTheFitMoves) {
  const ArticulatedModel start = quadruped_model(1);
  const int B = start.skeleton.size();
  const std::vector<int> before = dominant_bones(start.weights);
  std::vector<int> count(B, 0), children(B, 0);
  for (int b : before) ++count[b];
  for (const Bone& bone : start.skeleton.bones)
    if (bone.parent >= 0) ++children[bone.parent];
  int leg = -1;
  for (int b = 1; b < B; ++b)
    if (children[b] == 0 && (leg < 0 || count[b] > count[leg])) leg = b;
  ASSERT_GE(leg, 1);
  ASSERT_GE(count[leg], 15);
  ArticulatedModel truth = start;
  const double shift = 2.0 * start.skeleton.bones[leg].radius;
  for (int n = 0; n < start.num_vertices(); ++n)
    if (before[n] == leg) truth.vertices(n, 0) += shift;
  const Footage footage = render_footage(truth);

  CoarseFitOptions options;
  options.threads = 1;
  options.root_rounds = 0;
  const ArticulatedModel fitted = fit_coarse_model(start, footage, Flow{}, options);
  EXPECT_NEAR((fitted.weights - skinning_weights(fitted.vertices, fitted.gaussians)).cwiseAbs().maxCoeff(), 0, 1e-12);
  const std::vector<int> carried = dominant_bones(fitted.weights);
  const std::vector<int> stale = dominant_bones(skinning_weights(fitted.vertices, start.gaussians));
  double moved = 0;
  int kept = 0, kept_stale = 0;
  for (int n = 0; n < start.num_vertices(); ++n) {
    if (before[n] != leg) continue;
    moved += (fitted.vertices(n, 0) - start.vertices(n, 0)) / count[leg];
    kept += carried[n] == leg;
    kept_stale += stale[n] == leg;
  }
  std::printf("leg moved %.3f of %.3f; kept %d, with the bone's own Gaussian %d of %d\n", moved, shift, kept,
              kept_stale, count[leg]);
  EXPECT_GT(moved, 0.5 * shift);
  EXPECT_GE(kept, 0.85 * count[leg]);
  EXPECT_LT(kept_stale, kept - 0.15 * count[leg]);
}

// hold_shape_depth (the default): the shape moves in the canonical image plane only; the
// silhouettes of the neighbours, seen at other poses, would move it in depth as well.
TEST(CoarseFit, ShapeKeepsTheLiftsDepth) {
  ArticulatedModel truth = quadruped_model(5);
  truth.canonical_frame = 2;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (int t : {0, 1, 3, 4}) {
    const FramePose& p = truth.poses[t];
    const Eigen::Matrix3d R =
        turn * Eigen::AngleAxisd(p.rotations.row(0).norm(), p.rotations.row(0).normalized().transpose())
                   .toRotationMatrix();
    truth.poses[t] = root_pose(R, p.translation, truth.skeleton.size());
  }
  const Eigen::RowVector3d centre = truth.vertices.colwise().mean();
  truth.vertices.col(2) = ((truth.vertices.col(2).array() - centre(2)) * 1.3 + centre(2)).matrix();  // thicker
  const Footage footage = render_footage(truth);
  ArticulatedModel start = quadruped_model(5);
  start.canonical_frame = 2;
  CoarseFitOptions options = held_fit_options();
  ASSERT_TRUE(options.hold_shape_depth);
  const ArticulatedModel held = fit_coarse_model(start, footage, Flow{}, options);
  EXPECT_EQ(held.vertices.col(2), start.vertices.col(2));
  EXPECT_GT((held.vertices - start.vertices).cwiseAbs().maxCoeff(), 1e-4);  // it still moved
  options.hold_shape_depth = false;
  const ArticulatedModel free = fit_coarse_model(start, footage, Flow{}, options);
  EXPECT_GT((free.vertices.col(2) - start.vertices.col(2)).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(CoarseFit, EmptyCanonicalMaskAndBadOptionsAreClearErrors) {
  ArticulatedModel model = quadruped_model(2);
  Footage footage = render_footage(model);
  footage.masks[0].setTo(0);
  EXPECT_THROW(fit_coarse_model(model, footage, Flow{}), InputError);
  CoarseFitOptions options;
  options.rounds = 0;
  EXPECT_THROW(options.Check(), InputError);
}

TEST(CoarseFit, CancelStops) {
  ArticulatedModel model = quadruped_model(3);
  const Footage footage = render_footage(model);
  auto token = std::make_shared<CancelToken>();
  int calls = 0;
  Progress progress([&](const std::string&, double, const std::string&) {
    if (++calls == 2) token->cancel();
  }, token);
  EXPECT_THROW(fit_coarse_model(model, footage, Flow{}, {}, progress), Cancelled);
}

// On the DAVIS masks (S3O_DAVIS_TESTS=1; minutes, so not in the default suite): the goal
// of issue 4, canonical-frame IoU of 0.85 or more.
TEST(CoarseFit, DavisCanonicalFrameIoU) {
  if (!std::getenv("S3O_DAVIS_TESTS")) GTEST_SKIP() << "set S3O_DAVIS_TESTS=1 to fit the DAVIS clips";
  const std::string root = std::string(S3O_SHARED_DATA) + "/davis";
  if (!std::filesystem::exists(root)) GTEST_SKIP() << "no " << root;
  const char* only = std::getenv("S3O_DAVIS_SEQUENCE");
  for (const std::string seq : {"dog", "goat", "libby", "horsejump-high", "breakdance"}) {
    if (only && seq != only) continue;
    FootageOptions fo;
    fo.footage = root + "/" + seq + "/frames";
    fo.masks = root + "/" + seq + "/masks";
    const Footage footage = load_footage(fo);
    const auto t0 = std::chrono::steady_clock::now();
    const CoarseShape shape = build_coarse_shape(footage);
    const auto t1 = std::chrono::steady_clock::now();
    const ArticulatedModel initial = coarse_model_from_shape(shape, footage);
    CoarseFitOptions options;
    use_coarse_parts(shape, &options);
    if (getenv("NOPARTS")) options.part_labels = cv::Mat();
    if (getenv("NB")) options.neighbours = atoi(getenv("NB"));
    if (getenv("SYM")) options.energy.symmetry = atof(getenv("SYM"));
    if (getenv("LAP")) options.energy.laplacian = atof(getenv("LAP"));
    if (getenv("ROUNDS")) options.rounds = atoi(getenv("ROUNDS"));
    if (getenv("RIGID")) options.rigid_rounds = atoi(getenv("RIGID"));
    if (getenv("ROOTR")) options.root_rounds = atoi(getenv("ROOTR"));
    const ArticulatedModel fitted = fit_coarse_model(initial, footage, Flow{}, options);
    if (getenv("DUMP")) {
      const int c = fitted.canonical_frame;
      cv::Mat a = render_silhouette(posed_vertices(fitted, c), fitted.faces, fitted.camera);
      cv::Mat b = render_silhouette(posed_vertices(initial, c), initial.faces, initial.camera);
      std::vector<cv::Mat> ch = {footage.masks[c], a, b};
      cv::Mat out; cv::merge(ch, out); cv::imwrite("/tmp/dump_" + seq + ".png", out);
    }
    const auto t2 = std::chrono::steady_clock::now();
    const int c = fitted.canonical_frame;
    const double before = model_iou(initial, footage, c), after = model_iou(fitted, footage, c);
    double mean = 0;
    for (int t = 0; t < footage.num_frames(); ++t) mean += model_iou(fitted, footage, t);
    mean /= std::max(1, footage.num_frames());
    std::printf("[ coarse   ] %s: canonical %d, %d bones, %d vertices, IoU %.3f -> %.3f, all frames %.3f, "
                "shape %.1f s, fit %.1f s, focal %.0f -> %.0f\n",
                seq.c_str(), c, fitted.skeleton.size(), fitted.num_vertices(), before, after, mean,
                std::chrono::duration<double>(t1 - t0).count(), std::chrono::duration<double>(t2 - t1).count(),
                initial.camera.fx, fitted.camera.fx);
    if (seq == "dog" || seq == "goat" || seq == "libby") EXPECT_GE(after, 0.85) << seq;
  }
}

}  // namespace
}  // namespace s3o
