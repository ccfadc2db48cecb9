#include "s3o/fine/energy_solve.h"

#include <gtest/gtest.h>

#include "s3o/core/error.h"
#include "s3o/fine/motion_and_shape.h"
#include "s3o/fine/observations.h"
#include "s3o/fine/test_scenes.h"

namespace s3o {
namespace {

using testing::quadruped_model;
using testing::render_footage;

// The truth moves sideways between two frames; the start has frame 1 where frame 0 is.
// The flow alone (no silhouettes) must carry it across; the silhouettes alone too.
TEST(FineEnergySolve, FlowAndSilhouettesEachRecoverATranslation) {
  ArticulatedModel truth = quadruped_model(2);
  truth.poses[1].translation += Eigen::Vector3d(0.04, 0.02, 0);
  const Footage footage = render_footage(truth);
  const Observations obs = make_observations(footage, testing::exact_flow(truth));
  for (int mode = 0; mode < 2; ++mode) {
    FitState state = make_fit_state(truth);
    state.poses[1] = state.poses[0];
    EnergyOptions e;
    if (mode == 0) e.outside = e.coverage = 0;  // flow only
    else e.flow = 0;                            // silhouettes only
    SolveRequest request;
    request.frames = {0, 1};
    request.motion = {FrameMotion::kFixed, FrameMotion::kRoot};
    for (int round = 0; round < 3; ++round) {
      request.offset = round;
      const SolveReport r = solve_energy(state, obs, e, request);
      EXPECT_TRUE(r.solved);
      EXPECT_GT(r.residual_blocks, 0);
      EXPECT_LE(r.final_cost, r.initial_cost);
    }
    EXPECT_LT((state.poses[1].translation - truth.poses[1].translation).norm(), 0.004) << "mode " << mode;
    EXPECT_EQ(state.poses[0].translation, truth.poses[0].translation);  // held
  }
}

// The face term alone (mesh -> mask on faces' centroids) pulls a displaced frame back in;
// it is on by default (the coarse fit's and the fine phase's), and its settings are checked.
TEST(FineEnergySolve, OutsideFacesAlonePullAFrameBackIn) {
  ArticulatedModel truth = quadruped_model(2);
  const Footage footage = render_footage(truth);
  const Observations obs = make_observations(footage, Flow{});
  FitState state = make_fit_state(truth);
  state.poses[1].translation += Eigen::Vector3d(0.05, 0.03, 0);
  const double before = (state.poses[1].translation - truth.poses[1].translation).norm();
  EnergyOptions e;
  EXPECT_GT(e.outside_faces, 0.0);
  EXPECT_GT(FineOptions::default_energy().outside_faces, 0.0);
  e.outside = e.coverage = e.flow = 0;
  e.outside_faces = 1.0;
  e.outside_face_margin = 0.0;
  SolveRequest request;
  request.frames = {1};
  request.motion = {FrameMotion::kFixed, FrameMotion::kRoot};
  request.smoothness = false;
  for (int round = 0; round < 4; ++round) {
    request.offset = round;
    const SolveReport r = solve_energy(state, obs, e, request);
    if (round == 0) EXPECT_GT(r.residual_blocks, 0);
    EXPECT_LE(r.final_cost, r.initial_cost);
  }
  EXPECT_LT((state.poses[1].translation - truth.poses[1].translation).norm(), 0.5 * before);
  e.outside_faces = -1;
  EXPECT_THROW(e.Check(), InputError);
  e.outside_faces = 1;
  e.outside_face_stride = 0;
  EXPECT_THROW(e.Check(), InputError);
}

TEST(FineEnergySolve, FocalLengthStaysNearItsPriorAndShapeMovesOnlyWhenAsked) {
  const ArticulatedModel truth = quadruped_model(1);
  const Footage footage = render_footage(truth);
  const Observations obs = make_observations(footage, Flow{});
  FitState state = make_fit_state(truth);
  state.vertices *= 1.05;  // a little too big
  const RowMatrixX3d start = state.vertices;
  SolveRequest request;
  request.frames = {0};
  request.motion = {FrameMotion::kFixed};
  request.move_focal = true;
  solve_energy(state, obs, EnergyOptions(), request);
  EXPECT_EQ(state.vertices, start);
  EXPECT_LT(state.focal, truth.camera.fx);          // shrinks the image
  EXPECT_GT(state.focal, 0.8 * truth.camera.fx);    // but the prior holds it
  request.move_focal = false;
  request.move_shape = true;
  const double focal = state.focal;
  solve_energy(state, obs, EnergyOptions(), request);
  EXPECT_EQ(state.focal, focal);
  EXPECT_NE(state.vertices, start);
}

// A leg twisted about its own axis looks nearly the same in the silhouette (its
// cross-sections are nearly round): the footage turns back little of it (0.4 rad -> 0.16
// here). The rest prior turns back the rest; it is off unless asked for.
TEST(FineEnergySolve, TheRestPriorTurnsBackWhatTheFootageDoesNotSee) {
  const ArticulatedModel truth = quadruped_model(1);
  const Footage footage = render_footage(truth);
  const Observations obs = make_observations(footage, Flow{});
  const int leg = testing::bone_named(truth.skeleton, "pair");
  ASSERT_GE(leg, 1);
  const FitState start = make_fit_state(truth);
  auto solved_twist = [&](double rest) {
    EnergyOptions e;
    e.rest_prior = rest;
    return testing::solved_twist(start, obs, e, leg, 0.4);
  };
  const double without = solved_twist(0), with = solved_twist(10);
  EXPECT_GT(without, 0.1) << "the silhouette alone should see little of a twist";
  EXPECT_LT(with, 0.25 * without) << without;
  EXPECT_EQ(FineOptions::default_energy().rest_prior, 0);
  EnergyOptions bad;
  bad.rest_prior = -1;
  EXPECT_THROW(bad.Check(), InputError);
}

// A leg twisted about its own axis has turned out of the body's plane of symmetry, which the
// silhouette hardly sees; the limb-plane prior turns it back. A leg the footage shows bent
// in the plane is found bent: the prior leaves that to the footage.
TEST(FineEnergySolve, TheLimbPlanePriorHoldsALegToBendingInThePlane) {
  const ArticulatedModel truth = quadruped_model(1);
  const Observations obs = make_observations(render_footage(truth), Flow{});
  const FitState start = make_fit_state(truth);
  ASSERT_FALSE(start.symmetric_bones.empty());
  const int leg = start.symmetric_bones[0][0];
  int blocks_without = 0, blocks_with = 0;
  auto twist_left = [&](const FitState& state, double weight, int* blocks) {
    EnergyOptions e;
    e.limb_plane = weight;
    return testing::solved_twist(state, obs, e, leg, 0.4, blocks);
  };
  const double without = twist_left(start, 0, &blocks_without), with = twist_left(start, 20, &blocks_with);
  EXPECT_GT(without, 0.1) << "the silhouette alone should see little of a twist";
  EXPECT_LT(with, 0.25 * without) << without;
  EXPECT_EQ(blocks_with - blocks_without, 2 * static_cast<int>(start.symmetric_bones.size()));

  // Bending in the plane is left to the footage: a leg the footage shows bent about z is
  // found bent (without the prior, the single frame's fit wanders off out of the plane).
  ArticulatedModel bent = truth;
  bent.poses[0].rotations.row(leg) << 0, 0, 0.3;
  const Observations bent_obs = make_observations(render_footage(bent), Flow{});
  auto bend = [&](double weight) {
    EnergyOptions e;
    e.limb_plane = weight;
    return testing::solved_rotation(start, bent_obs, e, leg, Eigen::Vector3d::Zero());
  };
  const Eigen::Vector3d free = bend(0), held = bend(20);
  const Eigen::Vector3d true_bend(0, 0, 0.3);
  EXPECT_LT((held - true_bend).norm(), 0.1) << held.transpose();
  EXPECT_LT((held - true_bend).norm(), (free - true_bend).norm()) << free.transpose();

  // Only the mirrored bones are held: one block per bone of a pair and moving frame.
  FitState one_pair = start;
  one_pair.symmetric_bones.resize(1);
  twist_left(one_pair, 0, &blocks_without);
  twist_left(one_pair, 20, &blocks_with);
  EXPECT_EQ(blocks_with - blocks_without, 2);
  EXPECT_GT(FineOptions::default_energy().limb_plane, 0);
  EXPECT_EQ(FineOptions::default_tracking().energy.limb_plane, 0);
  EnergyOptions bad;
  bad.limb_plane = -1;
  EXPECT_THROW(bad.Check(), InputError);
}

// The bones without a mirror (here the head's and the tail's) are held the same way by the
// midline-plane prior, and only they: it adds one block per such bone and moving frame.
TEST(FineEnergySolve, TheMidlinePlanePriorHoldsTheBonesWithoutAMirror) {
  const ArticulatedModel truth = quadruped_model(1);
  const Observations obs = make_observations(render_footage(truth), Flow{});
  const FitState start = make_fit_state(truth);
  std::vector<uint8_t> paired(start.skeleton.size(), 0);
  for (const auto& pair : start.symmetric_bones)
    for (int bone : pair) paired[bone] = 1;
  std::vector<int> midline;
  for (int b = 1; b < start.skeleton.size(); ++b)
    if (!paired[b]) midline.push_back(b);
  ASSERT_FALSE(midline.empty());
  auto twist = [&](int bone, double weight, int* blocks) {
    EnergyOptions e;
    e.midline_plane = weight;
    return testing::solved_twist(start, obs, e, bone, 0.4, blocks);
  };
  int blocks_without = 0, blocks_with = 0;
  const double without = twist(midline[0], 0, &blocks_without), with = twist(midline[0], 20, &blocks_with);
  EXPECT_GT(without, 0.1) << "the silhouette alone should see little of a twist";
  EXPECT_LT(with, 0.25 * without) << without;
  EXPECT_EQ(blocks_with - blocks_without, static_cast<int>(midline.size()));
  // Every bone mirrored: nothing left for it to hold.
  FitState all_paired = start;
  for (size_t i = 0; i < midline.size(); ++i) all_paired.symmetric_bones.push_back({midline[i], midline[i]});
  EnergyOptions e;
  e.midline_plane = 20;
  int blocks_all_paired = 0;
  testing::solved_twist(all_paired, obs, e, midline[0], 0.4, &blocks_all_paired);
  EXPECT_EQ(blocks_all_paired, blocks_without);
  EXPECT_EQ(FineOptions::default_energy().midline_plane, 0);
  EnergyOptions bad;
  bad.midline_plane = -1;
  EXPECT_THROW(bad.Check(), InputError);
}

TEST(FineEnergySolve, UnusableFramesAndEmptyRequests) {
  const ArticulatedModel truth = quadruped_model(2);
  Footage footage = render_footage(truth);
  footage.masks[1].setTo(0);
  const Observations obs = make_observations(footage, Flow{});
  EXPECT_TRUE(obs.frames[0].usable);
  EXPECT_FALSE(obs.frames[1].usable);
  FitState state = make_fit_state(truth);
  SolveRequest request;
  request.frames = {1};
  const SolveReport r = solve_energy(state, obs, EnergyOptions(), request);
  EXPECT_FALSE(r.solved);  // nothing to fit in frame 1 alone
  EXPECT_EQ(r.residual_blocks, 0);
  request.frames = {};
  EXPECT_FALSE(solve_energy(state, obs, EnergyOptions(), request).solved);
  request.frames = {2};
  EXPECT_THROW(solve_energy(state, obs, EnergyOptions(), request), InputError);
  request.frames = {0};
  request.motion = {FrameMotion::kFull};
  EXPECT_THROW(solve_energy(state, obs, EnergyOptions(), request), InputError);
  request.motion.clear();
  request.frame_weight = {1.0, -1.0};
  EXPECT_THROW(solve_energy(state, obs, EnergyOptions(), request), InputError);
  EnergyOptions bad;
  bad.flow_stride = 0;
  EXPECT_THROW(bad.Check(), InputError);
}

TEST(FineObservations, DegenerateMasksAndMismatchedFlow) {
  const ArticulatedModel truth = quadruped_model(3);
  Footage footage = render_footage(truth);
  footage.masks[1].setTo(0);
  footage.masks[2].setTo(0);
  footage.masks[2].at<uint8_t>(10, 10) = 255;
  const Flow flow = testing::exact_flow(truth);
  const Observations obs = make_observations(footage, flow);
  EXPECT_TRUE(obs.frames[0].usable && obs.frames[0].field);
  EXPECT_FALSE(obs.frames[1].usable || obs.frames[1].field);
  EXPECT_FALSE(obs.frames[2].usable);
  EXPECT_EQ(obs.frames[2].area, 1);
  EXPECT_TRUE(obs.has_flow(0) && obs.has_flow(1));
  EXPECT_FALSE(obs.has_flow(2) || obs.has_flow(-1));
  Flow shorter = flow;
  shorter.forward.pop_back();
  EXPECT_THROW(make_observations(footage, shorter), InputError);
  EXPECT_EQ(make_observations(footage, Flow{}).pairs.size(), 0u);
}

}  // namespace
}  // namespace s3o
