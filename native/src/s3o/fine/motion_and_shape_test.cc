#include "s3o/fine/motion_and_shape.h"

#include <algorithm>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/fine/test_scenes.h"

namespace s3o {
namespace {

using testing::model_iou;
using testing::quadruped_model;
using testing::render_footage;

// A walk: the root moves right and the legs swing, frame by frame.
ArticulatedModel walking_truth(int T) {
  ArticulatedModel m = quadruped_model(T);
  m.canonical_frame = 0;
  const int B = m.skeleton.size();
  for (int t = 0; t < T; ++t) {
    FramePose& p = m.poses[t];
    p.translation.x() += 0.02 * t;
    for (int b = 1; b < B; ++b) {
      const std::string& name = m.skeleton.bones[b].name;
      if (name.rfind("pair", 0) != 0) continue;  // the symmetric limbs
      const double side = name.back() == 'L' ? 1.0 : -1.0;
      p.rotations.row(b) << 0, 0, side * 0.25 * std::sin(0.5 * t);
    }
  }
  return m;
}

TEST(FineMotionAndShape, FollowsASyntheticWalk) {
  const int T = 6;
  const ArticulatedModel truth = walking_truth(T);
  const Footage footage = render_footage(truth);
  const Flow flow = testing::exact_flow(truth);
  ArticulatedModel start = truth;
  for (int t = 0; t < T; ++t) start.poses[t] = truth.poses[0];
  FineOptions options;
  options.epochs = 2;
  options.rounds = 2;
  options.threads = 2;
  FineReport report;
  const ArticulatedModel fitted = fit_motion_and_shape(start, footage, flow, options, {}, &report);
  double worst = 1;
  for (int t = 0; t < T; ++t) worst = std::min(worst, model_iou(fitted, footage, t));
  EXPECT_GE(worst, 0.9) << "mean " << report.mean_iou;
  // The IoU at each stage: the canonical pose in every frame, the tracking, each epoch.
  std::vector<std::string> names;
  for (const FineStage& s : report.stages) names.push_back(s.name);
  EXPECT_EQ(names, (std::vector<std::string>{"start", "tracked", "epoch 1", "epoch 2"}));
  ASSERT_EQ(report.stages.size(), 4u);
  EXPECT_GT(report.stages[0].canonical_iou, 0.95);  // the truth's own pose
  EXPECT_LT(report.stages[0].mean_iou, report.stages[1].mean_iou - 0.05);  // the walk moved on
  EXPECT_EQ(report.stages.back().mean_iou, report.mean_iou);
  // The clip's agreement, on the pose hypotheses' scale: the fit moves with the exact flow
  // to within a pixel, but not to nothing (the flow's points are measured).
  EXPECT_GT(report.mean_flow_error, 0.0);
  EXPECT_LT(report.mean_flow_error, 1.0);
  EXPECT_DOUBLE_EQ(report.agreement, 100.0 * (1.0 - report.mean_iou) + report.mean_flow_error);
  for (const FineStage& s : report.stages) {
    EXPECT_GE(s.mean_iou, 0.0) << s.name;
    EXPECT_LE(s.mean_iou, 1.0) << s.name;
  }
  // The posed vertices follow the truth's (same mesh until a resampling).
  if (fitted.num_vertices() == truth.num_vertices()) {
    double err = 0;
    for (int t = 0; t < T; ++t) err += (posed_vertices(fitted, t) - posed_vertices(truth, t)).rowwise().norm().mean();
    const double extent = (truth.vertices.colwise().maxCoeff() - truth.vertices.colwise().minCoeff()).norm();
    EXPECT_LT(err / T, 0.05 * extent);
  }
}

FineOptions quick_options() {
  FineOptions o;
  o.epochs = 2;
  o.rounds = 1;
  o.threads = 2;
  return o;
}

// The walking model over T frames, rendered, with its exact flow.
struct WalkingScene {
  ArticulatedModel truth;
  Footage footage;
  Flow flow;
};

WalkingScene walking_scene(int T) {
  WalkingScene s;
  s.truth = walking_truth(T);
  s.footage = render_footage(s.truth);
  s.flow = testing::exact_flow(s.truth);
  return s;
}

// Degenerate frames: an empty mask, a mask of a few pixels, and the subject walking out
// of the image. The fit must go through with finite poses, and the bundle must validate.
TEST(FineMotionAndShape, DegenerateFramesGiveNoNaNAndAValidBundle) {
  const int T = 6;
  ArticulatedModel truth = walking_truth(T);
  truth.poses[5].translation.x() += 1.2;  // mostly out of the image on the right
  Footage footage = render_footage(truth);
  footage.masks[2].setTo(0);                                           // empty
  footage.masks[3].setTo(0);
  cv::rectangle(footage.masks[3], cv::Rect(150, 100, 2, 2), 255, cv::FILLED);  // tiny
  const Flow flow = testing::exact_flow(truth);
  ArticulatedModel start = truth;
  for (int t = 0; t < T; ++t) start.poses[t] = truth.poses[0];
  FineOptions options = quick_options();
  options.epochs = 3;
  int epochs_seen = 0;
  options.skeleton_update = [&](ArticulatedModel& m, int epoch) {
    EXPECT_EQ(m.num_frames(), T);
    EXPECT_EQ(epoch, epochs_seen);
    ++epochs_seen;
    return SkeletonStep{};
  };
  FineReport report;
  const ArticulatedModel fitted = fit_motion_and_shape(start, footage, flow, options, {}, &report);
  // A hook that changed nothing settled the skeleton at once: one more epoch ended it.
  EXPECT_EQ(epochs_seen, 1);
  EXPECT_EQ(report.settled_after, 1);
  EXPECT_EQ(report.epochs_run, 2);
  ASSERT_FALSE(report.stages.empty());
  EXPECT_EQ(report.stages.back().name, "epoch 2");  // a hook that changed nothing is no stage
  EXPECT_EQ(report.stages.size(), 4u);
  for (int t = 0; t < T; ++t) {
    EXPECT_TRUE(fitted.poses[t].translation.allFinite()) << t;
    EXPECT_TRUE(fitted.poses[t].rotations.allFinite()) << t;
    EXPECT_TRUE(posed_vertices(fitted, t).allFinite()) << t;
  }
  EXPECT_TRUE(fitted.vertices.allFinite());
  EXPECT_TRUE(std::isfinite(fitted.camera.fx) && fitted.camera.fx > 0);
  EXPECT_GT(model_iou(fitted, footage, 1), 0.85);
  const Bundle bundle = make_bundle(fitted, footage, {{"fine_s", 1.0}}, {});
  EXPECT_NO_THROW(validate_bundle(bundle));
}

// The M-step's model is the next epoch's start whenever the hook changed it, also when
// only its Gaussians moved (bone shifting with no joint moved), and the report tells
// such updates from those that changed the skeleton.
TEST(FineMotionAndShape, TheMStepsModelIsTakenEvenWhenTheSkeletonStayed) {
  const WalkingScene w = walking_scene(4);
  const ArticulatedModel& truth = w.truth;
  FineOptions options = quick_options();
  options.epochs = 3;
  options.resample_every = 0;
  Eigen::MatrixXd centers;
  Eigen::Vector3d tail;
  const int leaf = truth.skeleton.size() - 1;
  options.skeleton_update = [&](ArticulatedModel& m, int epoch) {
    if (epoch == 0) {
      m.gaussians.centers.col(1).array() += 0.01;
      centers = m.gaussians.centers;
    } else {
      m.skeleton.bones[leaf].tail.y() -= 0.01;
      tail = m.skeleton.bones[leaf].tail;
    }
    return SkeletonStep{true, true};
  };
  FineReport report;
  const ArticulatedModel fitted = fit_motion_and_shape(truth, w.footage, w.flow, options, {}, &report);
  EXPECT_EQ(fitted.gaussians.centers, centers);
  EXPECT_EQ(fitted.skeleton.bones[leaf].tail, tail);
  EXPECT_EQ(report.model_updates, 2);
  EXPECT_EQ(report.skeleton_changes, 1);
  std::vector<std::string> names;
  for (const FineStage& s : report.stages) names.push_back(s.name);
  EXPECT_EQ(names, (std::vector<std::string>{"start", "tracked", "epoch 1", "M-step 1", "epoch 2", "M-step 2",
                                             "epoch 3"}));
  // The skeleton changed at every M-step: the epoch budget ended the alternation.
  EXPECT_EQ(report.settled_after, 0);
  EXPECT_EQ(report.epochs_run, 3);
}

// E- and M-steps alternate until an M-step leaves the skeleton as it was (Algorithm 1:
// until the skeleton stops changing); the next E-step is the last, and it starts from that
// M-step's model, which may still differ from the E-step's (here: its Gaussians moved).
TEST(FineMotionAndShape, TheAlternationEndsOnceTheSkeletonSettles) {
  const WalkingScene w = walking_scene(4);
  const ArticulatedModel& truth = w.truth;
  FineOptions options = quick_options();
  options.epochs = 6;
  options.resample_every = 0;
  const int leaf = truth.skeleton.size() - 1;
  std::vector<int> calls;
  Eigen::MatrixXd centers;
  options.skeleton_update = [&](ArticulatedModel& m, int epoch) {
    calls.push_back(epoch);
    if (epoch == 0) {
      m.skeleton.bones[leaf].tail.y() -= 0.01;  // the skeleton changes
      return SkeletonStep{true, true};
    }
    m.gaussians.centers.col(1).array() += 0.01;  // only the Gaussians move: settled
    centers = m.gaussians.centers;
    return SkeletonStep{true, false};
  };
  FineReport report;
  const ArticulatedModel fitted = fit_motion_and_shape(truth, w.footage, w.flow, options, {}, &report);
  EXPECT_EQ(calls, (std::vector<int>{0, 1}));
  EXPECT_EQ(report.settled_after, 2);
  EXPECT_EQ(report.epochs_run, 3);
  EXPECT_EQ(report.model_updates, 2);
  EXPECT_EQ(report.skeleton_changes, 1);
  EXPECT_EQ(fitted.gaussians.centers, centers);
  EXPECT_EQ(report.stages.back().name, "epoch 3");
}

TEST(FineMotionAndShape, CancelStopsTheSolve) {
  const ArticulatedModel truth = walking_truth(4);
  const Footage footage = render_footage(truth);
  const Flow flow = testing::exact_flow(truth);
  auto token = std::make_shared<CancelToken>();
  int calls = 0;
  std::string last;
  Progress progress([&](const std::string& phase, double, const std::string& message) {
    EXPECT_EQ(phase, "fine");
    last = message;
    if (++calls == 3) token->cancel();
  }, token);
  EXPECT_THROW(fit_motion_and_shape(truth, footage, flow, quick_options(), progress), Cancelled);
  EXPECT_EQ(calls, 3) << last;  // nothing reported after the cancel
  // Inside a single Ceres solve: the iteration callback aborts it.
  FitState state = make_fit_state(truth);
  const Observations obs = make_observations(footage, flow);
  auto token2 = std::make_shared<CancelToken>();
  Progress cancelled([&](const std::string&, double, const std::string&) { token2->cancel(); }, token2);
  ProgressClock clock(cancelled, "fine", 0.0);
  SolveRequest request;
  request.frames = {0, 1, 2, 3};
  request.max_iterations = 50;
  EXPECT_THROW(solve_energy(state, obs, FineOptions::default_energy(), request, &clock), Cancelled);
}

TEST(FineMotionAndShape, SameInputSameResult) {
  const ArticulatedModel truth = walking_truth(4);
  const Footage footage = render_footage(truth);
  const Flow flow = testing::exact_flow(truth);
  ArticulatedModel start = truth;
  for (int t = 0; t < 4; ++t) start.poses[t] = truth.poses[0];
  const ArticulatedModel a = fit_motion_and_shape(start, footage, flow, quick_options());
  const ArticulatedModel b = fit_motion_and_shape(start, footage, flow, quick_options());
  EXPECT_EQ(a.vertices, b.vertices);
  for (int t = 0; t < 4; ++t) {
    EXPECT_EQ(a.poses[t].rotations, b.poses[t].rotations);
    EXPECT_EQ(a.poses[t].translation, b.poses[t].translation);
  }
  EXPECT_EQ(a.camera.fx, b.camera.fx);
}

TEST(FineMotionAndShape, BadInputsAreClearErrors) {
  FineOptions o;
  o.warmup_epochs = o.epochs + 1;
  EXPECT_THROW(o.Check(), InputError);
  o = FineOptions();
  o.energy.flow = -1;
  EXPECT_THROW(o.Check(), InputError);
  const ArticulatedModel m = walking_truth(3);
  Footage footage = render_footage(m);
  footage.masks[m.canonical_frame].setTo(0);
  EXPECT_THROW(fit_motion_and_shape(m, footage, Flow{}), InputError);
  const Footage shorter = render_footage(walking_truth(2));
  EXPECT_THROW(fit_motion_and_shape(m, shorter, Flow{}), InputError);
}

}  // namespace
}  // namespace s3o
