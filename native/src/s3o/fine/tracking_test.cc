#include "s3o/fine/tracking.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "s3o/core/error.h"
#include "s3o/fine/hypotheses.h"
#include "s3o/fine/observations.h"
#include "s3o/fine/test_scenes.h"

namespace s3o {
namespace {

using testing::quadruped_model;
using testing::render_footage;

// The symmetric leg bones of the quadruped ("pair..." names), each with its side.
std::vector<int> leg_bones(const ArticulatedModel& m) {
  std::vector<int> legs;
  for (int b = 1; b < m.skeleton.size(); ++b)
    if (m.skeleton.bones[b].name.rfind("pair", 0) == 0) legs.push_back(b);
  return legs;
}

// The angle between each leg bone's direction in the camera in frame t of `state` and of
// `truth` (a twist about a round limb's own axis is invisible, so it is not counted).
std::vector<double> leg_angles(const FitState& state, const ArticulatedModel& truth, int t) {
  const std::vector<Eigen::Matrix4d> G = bone_transforms(state.skeleton, state.poses[t]);
  const std::vector<Eigen::Matrix4d> H = bone_transforms(truth.skeleton, truth.poses[t]);
  std::vector<double> out;
  for (int b : leg_bones(truth)) {
    const Eigen::Vector3d d = truth.skeleton.bones[b].tail - truth.skeleton.bones[b].head;
    const Eigen::Vector3d got = G[b].topLeftCorner<3, 3>() * d, want = H[b].topLeftCorner<3, 3>() * d;
    const double c = got.dot(want) / std::max(1e-12, got.norm() * want.norm());
    out.push_back(std::acos(std::clamp(c, -1.0, 1.0)));
  }
  return out;
}

double mean_leg_angle(const FitState& state, const ArticulatedModel& truth, int t) {
  const std::vector<double> a = leg_angles(state, truth, t);
  double sum = 0;
  for (double x : a) sum += x;
  return a.empty() ? 0.0 : sum / a.size();
}

// A trot: the root moves forward and turns a little, the legs swing in opposite phase.
ArticulatedModel trotting_truth(int T, double amplitude) {
  ArticulatedModel m = quadruped_model(T);
  m.canonical_frame = 0;
  for (int t = 0; t < T; ++t) {
    FramePose& p = m.poses[t];
    p.translation.x() += 0.015 * t;
    p.rotations(0, 1) += 0.02 * t;
    for (int b : leg_bones(m)) {
      const double side = m.skeleton.bones[b].name.back() == 'L' ? 1.0 : -1.0;
      p.rotations.row(b) << 0, 0, side * amplitude * std::sin(0.45 * t);
    }
  }
  return m;
}

TEST(FineTracking, FollowsASyntheticArticulatedMotion) {
  const int T = 6;
  const ArticulatedModel truth = trotting_truth(T, 0.35);
  ASSERT_GE(leg_bones(truth).size(), 4u);
  const Footage footage = render_footage(truth);
  const Observations obs = make_observations(footage, testing::exact_flow(truth));
  ArticulatedModel start = truth;
  for (int t = 1; t < T; ++t) start.poses[t] = truth.poses[0];
  FitState state = make_fit_state(start);
  TrackingOptions options;
  options.threads = 2;
  const TrackingReport report = track_frames(state, obs, 0, 0, options);
  EXPECT_EQ(report.frames, T - 1);
  double worst_angle = 0, worst_iou = 1, mean_angle = 0;
  int count = 0;
  for (int t = 1; t < T; ++t) {
    for (double angle : leg_angles(state, truth, t)) {
      worst_angle = std::max(worst_angle, angle);
      mean_angle += angle;
      ++count;
    }
    worst_iou = std::min(worst_iou, silhouette_iou(render_frame(state, t, false).silhouette, footage.masks[t]));
  }
  mean_angle /= std::max(1, count);
  EXPECT_LT(mean_angle, 0.05) << "radians";   // the swing is +-0.35
  EXPECT_LT(worst_angle, 0.15) << "radians";
  EXPECT_GT(worst_iou, 0.95);
}

// Two frames of a trot whose second frame starts with the legs of each pair exchanged:
// the silhouette alone cannot tell them apart (mirror images in depth), the flow from the
// first frame can. The hypothesis step must take the swap back.
TEST(FineTracking, HypothesesPickTheRightMirror) {
  const ArticulatedModel truth = trotting_truth(2, 0.4);
  const Footage footage = render_footage(truth);
  const Observations obs = make_observations(footage, testing::exact_flow(truth));
  FitState state = make_fit_state(truth);
  ASSERT_FALSE(limb_groups(state.skeleton, state.symmetric_bones).empty());
  std::vector<int> all_pairs;
  for (int k = 0; k < static_cast<int>(state.symmetric_bones.size()); ++k) all_pairs.push_back(k);
  state.poses[1] = swap_limbs(state, truth.poses[1], all_pairs);
  // The swapped start covers the mask about as well as the truth: ambiguous.
  const double swapped_iou = silhouette_iou(render_frame(state, 1, false).silhouette, footage.masks[1]);
  EXPECT_GT(swapped_iou, 0.85);

  auto leg_error = [&](const FitState& s) {
    double e = 0;
    for (int b : leg_bones(truth)) e += (s.poses[1].rotations.row(b) - truth.poses[1].rotations.row(b)).norm();
    return e;
  };
  TrackingOptions options;
  options.hypothesis.always = true;
  options.threads = 1;
  FitState without = state;
  TrackingOptions plain = options;
  plain.hypotheses = false;
  track_frame(without, obs, 1, 0, plain, nullptr);
  TrackingReport report;
  track_frame(state, obs, 1, 0, options, &report);
  EXPECT_EQ(report.hypotheses_tried, 1);
  EXPECT_EQ(report.hypotheses_taken, 1);
  EXPECT_LT(leg_error(state), 0.1 * leg_bones(truth).size());
  EXPECT_LT(leg_error(state), leg_error(without));
}

// A bound whose legs (both of each pair together) swing from +0.6 to -0.6 rad between frames
// 1 and 2 and back between 3 and 4: further in one frame than a start from the neighbour can
// follow. Frame 4 shows again the silhouette of frames 0 and 1, tracked before it; retrieval
// must take their pose back, and leave frames 2 and 3 (whose poses the clip has not shown
// before) as the tracking left them.
TEST(FineTracking, RetrievalTakesBackAPoseTheClipShowed) {
  const int T = 5;
  const double swing[T] = {0.6, 0.6, -0.6, -0.6, 0.6};
  ArticulatedModel truth = quadruped_model(T);
  truth.canonical_frame = 0;
  for (int t = 0; t < T; ++t) {
    truth.poses[t].translation.x() += 0.01 * t;
    for (int b : leg_bones(truth)) truth.poses[t].rotations.row(b) << 0, 0, swing[t];
  }
  const Footage footage = render_footage(truth);
  const Observations obs = make_observations(footage, testing::exact_flow(truth));
  ArticulatedModel start = truth;
  for (int t = 1; t < T; ++t) start.poses[t] = truth.poses[0];

  TrackingOptions options;
  options.hypotheses = false;
  options.threads = 2;
  // The scene's legs are thin: lost, they still leave the body's IoU near 0.87.
  options.retrieval.below_iou = 0.95;
  TrackingOptions plain = options;
  plain.retrieval.candidates = 0;
  FitState with = make_fit_state(start), without = make_fit_state(start);
  const TrackingReport report = track_frames(with, obs, 0, 0, options);
  const TrackingReport none = track_frames(without, obs, 0, 0, plain);
  EXPECT_EQ(none.retrievals_tried, 0);
  EXPECT_GE(report.retrievals_tried, 1);
  EXPECT_GE(report.retrievals_taken, 1);
  auto iou = [&](const FitState& s, int t) {
    return silhouette_iou(render_frame(s, t, false).silhouette, footage.masks[t]);
  };
  EXPECT_LT(iou(without, 4), options.retrieval.below_iou);  // lost without it
  EXPECT_GT(iou(with, 4), 0.95);
  // The retrieved pose is solved tied to frame 3, which stays lost (its flow and the
  // smoothness), so the legs come only part of the way: 0.82 -> 0.53 rad off when written.
  EXPECT_GT(mean_leg_angle(without, truth, 4), 0.7) << "radians";
  EXPECT_LT(mean_leg_angle(with, truth, 4), mean_leg_angle(without, truth, 4) - 0.2) << "radians";
  // Frames the clip never showed before are not helped: 2 and 3 stay as they were.
  for (int t = 2; t <= 3; ++t) EXPECT_NEAR(iou(with, t), iou(without, t), 1e-9);
}

TEST(FineTracking, LimbGroupsAndMirrorAlgebra) {
  const ArticulatedModel m = quadruped_model(1);
  const FitState state = make_fit_state(m);
  const auto groups = limb_groups(m.skeleton, m.symmetric_bones);
  size_t pairs = 0;
  for (const auto& g : groups) pairs += g.size();
  EXPECT_EQ(pairs, m.symmetric_bones.size());
  // Mirroring twice is the identity; turning twice too.
  FramePose p = trotting_truth(3, 0.3).poses[2];
  p.rotations(0, 2) += 0.2;
  auto same = [&](const FramePose& x, const FramePose& y) {
    double worst = (x.translation - y.translation).norm();
    for (int b = 0; b < x.num_bones(); ++b) {
      const Eigen::Vector3d a = x.rotations.row(b), c = y.rotations.row(b);
      auto R = [](const Eigen::Vector3d& w) {
        return Eigen::AngleAxisd(w.norm(), w.norm() > 0 ? w.normalized() : Eigen::Vector3d::UnitX()).toRotationMatrix();
      };
      worst = std::max(worst, (R(a) - R(c)).norm());
    }
    return worst;
  };
  EXPECT_LT(same(mirror_in_depth(state, mirror_in_depth(state, p)), p), 1e-6);
  EXPECT_LT(same(swap_limbs(state, swap_limbs(state, p, groups[0]), groups[0]), p), 1e-6);
  EXPECT_LT(same(turn_around(turn_around(p)), p), 1e-9);
  EXPECT_GT(same(swap_limbs(state, p, groups[0]), p), 0.1);
  EXPECT_EQ(mirrored_rotation(Eigen::Vector3d(1, 2, 3)), Eigen::Vector3d(-1, -2, 3));
}

TEST(FineTracking, BadOptionsAreClearErrors) {
  TrackingOptions o;
  o.rounds = 0;
  EXPECT_THROW(o.Check(), InputError);
  o = TrackingOptions();
  o.hypothesis_rounds = 5;
  EXPECT_THROW(o.Check(), InputError);
  for (auto bad : {+[](TrackingOptions& x) { x.retrieval.candidates = -1; },
                   +[](TrackingOptions& x) { x.retrieval.below_iou = 1.5; },
                   +[](TrackingOptions& x) { x.retrieval.margin = -1; },
                   +[](TrackingOptions& x) { x.retrieval.exclude_within = -1; }}) {
    o = TrackingOptions();
    bad(o);
    EXPECT_THROW(o.Check(), InputError);
  }
  FitState state = make_fit_state(quadruped_model(2));
  const Observations obs = make_observations(render_footage(quadruped_model(2)), Flow{});
  EXPECT_THROW(track_frames(state, obs, 1, 0, TrackingOptions()), InputError);
}

}  // namespace
}  // namespace s3o
