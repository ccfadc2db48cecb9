// The skeleton update on constructed scenes with known answers: tubes around chains of
// bones, posed by hand, with the exact optical flow of their posed meshes.
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "s3o/articulation/kinematics.h"
#include "s3o/articulation/skinning.h"
#include "s3o/core/error.h"
#include "s3o/render/camera.h"
#include "s3o/skeleton_update/bone_shifting.h"
#include "s3o/skeleton_update/debug_pictures.h"
#include "s3o/skeleton_update/joint_positions.h"
#include "s3o/skeleton_update/motion_evidence.h"
#include "s3o/skeleton_update/motion_transfer.h"
#include "s3o/skeleton_update/refinement.h"
#include "s3o/skeleton_update/skeleton_growth.h"
#include "s3o/skeleton_update/skeleton_update.h"
#include "s3o/skeleton_update/test_scenes.h"
#include "s3o/skeleton_update/upsample.h"

namespace s3o {
namespace {

using testing::chain_model;
using testing::footage_of;
using testing::random_model;

constexpr double kExact = 1e-9;  // relative posed-mesh change that counts as none

// The largest vertex move between the posed meshes of two models / the mesh's extent.
double posed_change(const ArticulatedModel& a, const ArticulatedModel& b) {
  return pose_change(posed_frames(a), posed_frames(b)).max;
}

// A valid tree with one root at 0 and a model whose parts agree.
void expect_valid(const ArticulatedModel& m) {
  EXPECT_NO_THROW(m.skeleton.Check());
  EXPECT_NO_THROW(m.Check());
  int roots = 0;
  for (const Bone& b : m.skeleton.bones) roots += b.parent < 0;
  EXPECT_EQ(roots, 1);
  EXPECT_EQ(m.skeleton.bones[0].parent, -1);
  EXPECT_TRUE(m.weights.allFinite());
  EXPECT_TRUE(m.gaussians.centers.allFinite());
  for (const FramePose& p : m.poses) EXPECT_TRUE(p.rotations.allFinite() && p.translation.allFinite());
  for (int n = 0; n < m.weights.rows(); ++n) {
    EXPECT_NEAR(m.weights.row(n).sum(), 1.0, 1e-9);
    EXPECT_LE((m.weights.row(n).array() > 0).count(), 4);
  }
}

// Three unit bones along x; the root drifts right, bone 1 swings about its joint, and
// bone 2 swings with it (`together`) or against it.
ArticulatedModel swinging_chain(bool together, int T = 8) {
  ArticulatedModel m = chain_model(3, T);
  for (int t = 0; t < T; ++t) {
    m.poses[t].translation.x() += 0.02 * t;
    m.poses[t].rotations.row(1) << 0, 0, 0.12 * t;
    m.poses[t].rotations.row(2) << 0, 0, together ? 0.0 : -0.5 * t;
  }
  return m;
}

SkeletonUpdateOptions quiet() {
  SkeletonUpdateOptions o;
  o.debug_pictures = false;
  return o;
}

TEST(SkeletonUpdateOptions, CheckNamesTheSetting) {
  SkeletonUpdateOptions o;
  EXPECT_NO_THROW(o.Check());
  o.merge_threshold = 1.5;
  try {
    o.Check();
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("t_o"), std::string::npos) << e.what();
  }
  o = {};
  o.joint_weight_threshold = 0;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.growth_factor = 1;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.part_margin = -1;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.part_cap_noise = 0;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.min_section_length = -0.1;
  EXPECT_THROW(o.Check(), InputError);
  const SkeletonUpdateOptions u = SkeletonUpdateOptions{}.upsample_stage();
  EXPECT_TRUE(u.upsample && !u.merge && !u.shift);
}

// --- carrying the motion across ---------------------------------------------------------

TEST(SkeletonUpdateMotion, SplittingKeepsThePosedMeshInEveryFrame) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 4; ++trial) {
    const ArticulatedModel m = random_model(6, 4, rng);
    std::vector<BoneSplit> splits;
    for (int b = 0; b < 6; b += 2) {
      const Bone& bone = m.skeleton.bones[b];
      splits.push_back({b, {bone.head, bone.head + 0.3 * (bone.tail - bone.head),
                            bone.head + 0.7 * (bone.tail - bone.head), bone.tail}, {}});
    }
    const SkeletonEdit e = split_bones(m, splits, {});
    expect_valid(e.model);
    EXPECT_EQ(e.model.skeleton.size(), 6 + 3 * 2);
    EXPECT_LT(posed_change(e.model, m), kExact);
  }
}

TEST(SkeletonUpdateMotion, UpsamplingKeepsThePosedMeshInEveryFrame) {
  std::mt19937 rng(5);
  const ArticulatedModel m = random_model(7, 5, rng);
  SkeletonUpdateOptions o;
  o.upsample_sections = 3;
  const SkeletonEdit e = upsample_skeleton(m, o);
  expect_valid(e.model);
  EXPECT_EQ(e.model.skeleton.size(), 21);
  EXPECT_LT(posed_change(e.model, m), kExact);
  // A split bone's later sections turn with it: identity local rotation.
  for (int b = 0; b < e.model.skeleton.size(); ++b)
    if (e.origin[b] < 0 && e.model.skeleton.bones[b].name.find('.') != std::string::npos)
      for (const FramePose& p : e.model.poses) EXPECT_LT(p.rotations.row(b).norm(), 1e-9);
}

TEST(SkeletonUpdateMotion, MergingBonesThatMoveAlikeKeepsThePosedMesh) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 4; ++trial) {
    ArticulatedModel m = random_model(6, 4, rng);
    // Bone 3 and its parent move as one in every frame.
    const int c = 3, p = m.skeleton.bones[c].parent;
    for (FramePose& pose : m.poses) pose.rotations.row(c).setZero();
    std::vector<int> group(6);
    for (int b = 0; b < 6; ++b) group[b] = b;
    group[c] = p;
    const SkeletonEdit e = merge_groups(m, group, {});
    expect_valid(e.model);
    EXPECT_EQ(e.model.skeleton.size(), 5);
    EXPECT_LT(posed_change(e.model, m), kExact) << "trial " << trial;
  }
}

TEST(SkeletonUpdateMotion, MergingBonesThatMovedApartKeepsTheHeavierMotion) {
  ArticulatedModel m = swinging_chain(false);
  std::vector<int> group = {0, 1, 1};
  const SkeletonEdit e = merge_groups(m, group, {});
  expect_valid(e.model);
  ASSERT_EQ(e.model.skeleton.size(), 2);
  const Eigen::VectorXd total = m.weights.colwise().sum();
  const int heavy = total[1] >= total[2] ? 1 : 2;
  EXPECT_EQ(e.model.skeleton.bones[1].name, m.skeleton.bones[heavy].name);
  // The merged bone turns as the heavier one did; the root is untouched.
  for (int t = 0; t < m.num_frames(); ++t) {
    const auto G_old = bone_transforms(m.skeleton, m.poses[t]);
    const auto G_new = bone_transforms(e.model.skeleton, e.model.poses[t]);
    EXPECT_LT((G_new[1].block<3, 3>(0, 0) - G_old[heavy].block<3, 3>(0, 0)).norm(), 1e-9);
    EXPECT_LT((G_new[0] - G_old[0]).norm(), 1e-9);
  }
  // What cannot be kept is the lighter bone's own motion: its vertices move.
  EXPECT_GT(posed_change(e.model, m), 1e-3);
}

// A body from the hips (origin) to the shoulders (2, 0, 0) with a tail hanging from its
// hip end and a neck going on from its shoulder end.
ArticulatedModel body_tail_neck(int T = 2) {
  Skeleton s;
  testing::add_bone(&s, "body", -1, {0, 0, 0}, {2, 0, 0}, 0.2);
  testing::add_bone(&s, "tail", 0, {0, 0, 0}, {-1, 0, 0}, 0.2);
  testing::add_bone(&s, "neck", 0, {2, 0, 0}, {3, 0, 0}, 0.2);
  return testing::tube_model(s, 0.2, 12, 12, T);
}

TEST(SkeletonUpdateMotion, ABodyMergedWithItsTailKeepsItsLength) {
  const ArticulatedModel m = body_tail_neck();
  // The tail hangs from the hip end: the merged body still spans hips to shoulders, so
  // the neck still hangs from its end.
  const Skeleton with_tail = merge_groups(m, {0, 0, 2}, {}).model.skeleton;
  ASSERT_EQ(with_tail.size(), 2);
  EXPECT_LT((with_tail.bones[0].head - Eigen::Vector3d(0, 0, 0)).norm(), 1e-12);
  EXPECT_LT((with_tail.bones[0].tail - Eigen::Vector3d(2, 0, 0)).norm(), 1e-12);
  // The neck goes on from the shoulder end: the merged bone reaches its tip.
  const Skeleton with_neck = merge_groups(m, {0, 1, 0}, {}).model.skeleton;
  ASSERT_EQ(with_neck.size(), 2);
  EXPECT_LT((with_neck.bones[0].tail - Eigen::Vector3d(3, 0, 0)).norm(), 1e-12);
}

TEST(SkeletonUpdateMotion, RefitRecoversThePosedMeshWhenJointsMove) {
  ArticulatedModel m = swinging_chain(false);
  std::vector<EditedBone> bones = unchanged_bones(m);
  bones[1].bone.head.x() += 0.15;  // a joint moved: the bone now turns about another point
  bones[0].bone.tail = bones[1].bone.head;
  const SkeletonEdit e = apply_edit(m, bones, {}, {}, {});
  const double carried = posed_change(e.model, m);
  ArticulatedModel refit = e.model;
  refit.poses = refit_motion(e.model, posed_frames(m), {});
  const double after = posed_change(refit, m);
  EXPECT_GT(carried, 1e-3);
  EXPECT_LT(after, 0.5 * carried) << carried << " -> " << after;
  // Frames that already matched are left as they were.
  EXPECT_LT((refit.poses[0].rotations - e.model.poses[0].rotations).norm(), 1e-12);
}

// --- the tree stays a tree ----------------------------------------------------------------

TEST(SkeletonUpdateTree, EveryOperationKeepsOneRootedTree) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 3; ++trial) {
    ArticulatedModel m = random_model(8, 3, rng);
    m.symmetric_bones = {{1, 2}};
    SkeletonUpdateOptions o;
    expect_valid(shift_bones(m, o).model);
    SkeletonHistory history;
    for (int b : end_bones(m.skeleton)) history.end_extent[m.skeleton.bones[b].name] = 1e-3;
    const SkeletonEdit grown = grow_skeleton(m, &history, o);
    expect_valid(grown.model);
    EXPECT_GT(grown.model.skeleton.size(), m.skeleton.size());
    // Merge every other edge, and groups of three.
    std::vector<int> group(8);
    for (int b = 0; b < 8; ++b) group[b] = b;
    for (int b = 1; b < 8; b += 2) group[b] = group[m.skeleton.bones[b].parent];
    const SkeletonEdit merged = merge_groups(m, group, o);
    expect_valid(merged.model);
    EXPECT_LT(merged.model.skeleton.size(), 8);
    const JointUpdate joints = update_joints(m, o);
    expect_valid(joints.edit.model);
    expect_valid(upsample_skeleton(m, o).model);
    std::set<std::string> names;
    for (const Bone& b : upsample_skeleton(grown.model, o).model.skeleton.bones) names.insert(b.name);
    EXPECT_EQ(static_cast<int>(names.size()), upsample_skeleton(grown.model, o).model.skeleton.size());
  }
}

TEST(SkeletonUpdateTree, ANonConnectedMergeGroupIsRefused) {
  const ArticulatedModel m = chain_model(3, 2);
  EXPECT_THROW(merge_groups(m, {0, 1, 0}, {}), InputError);
  EXPECT_THROW(split_bones(m, {{1, {Eigen::Vector3d(1, 0, 0)}, {}}}, {}), InputError);
}

// --- merging --------------------------------------------------------------------------------

TEST(SkeletonUpdateMerge, TwoBonesMovingTogetherMerge) {
  const ArticulatedModel m = swinging_chain(true);
  Footage footage;
  Flow flow;
  footage_of(m, &footage, &flow);
  const MotionEvidence ev = measure_motion(m, footage, flow, quiet());
  const auto agree = edge_agreement(m, ev, quiet());
  ASSERT_EQ(agree.size(), 2u);
  EXPECT_GE(agree[1].frames, 5);
  EXPECT_GT(agree[1].min_similarity, 0.95) << "bones 1 and 2 move together";
  EXPECT_LT(agree[0].min_similarity, 0.9) << "the root drifts while bone 1 swings";
  EXPECT_GE(agree[1].similarity, agree[1].min_similarity);
  const SkeletonEdit e = merge_bones(m, ev, quiet());
  expect_valid(e.model);
  ASSERT_EQ(e.model.skeleton.size(), 2);
  EXPECT_EQ(e.model.skeleton.bones[1].parent, 0);
  // The merged bone spans both: from bone 1's head to bone 2's tail.
  EXPECT_NEAR(e.model.skeleton.bones[1].head.x(), 1, 1e-9);
  EXPECT_NEAR(e.model.skeleton.bones[1].tail.x(), 3, 1e-9);
  EXPECT_LT(posed_change(e.model, m), kExact) << "they moved alike, so nothing moves";
}

TEST(SkeletonUpdateMerge, ThePapersRawCosineMergesThemToo) {
  const ArticulatedModel m = swinging_chain(true);
  Footage footage;
  Flow flow;
  footage_of(m, &footage, &flow);
  SkeletonUpdateOptions o = quiet();
  o.merge_relative_to_root = false;
  o.merge_quantile = 0;  // the paper's minimum over the frames
  o.merge_threshold = 0.95;  // and its middle t_o
  const MotionEvidence ev = measure_motion(m, footage, flow, o);
  EXPECT_GT(edge_agreement(m, ev, o)[1].similarity, 0.95);
  EXPECT_EQ(merge_bones(m, ev, o).model.skeleton.size(), 2);
}

TEST(SkeletonUpdateMerge, ALimbSwingingOnAFastBodyIsNotMergedIntoIt) {
  // The body runs right by 5 pixels a frame; its second bone swings slowly about the joint.
  ArticulatedModel m = chain_model(2, 8);
  for (int t = 0; t < 8; ++t) {
    m.poses[t].translation.x() += 0.1 * t;
    m.poses[t].rotations.row(1) << 0, 0, 0.04 * t;
  }
  Footage footage;
  Flow flow;
  footage_of(m, &footage, &flow);
  SkeletonUpdateOptions raw = quiet();
  raw.merge_relative_to_root = false;
  raw.merge_threshold = 0.95;
  const MotionEvidence ev = measure_motion(m, footage, flow, raw);
  // The raw flows point the same way (the run dominates): the paper's cosine would merge.
  EXPECT_GT(edge_agreement(m, ev, raw)[0].similarity, 0.95);
  EXPECT_EQ(merge_bones(m, ev, raw).model.skeleton.size(), 1);
  // Relative to the body the limb moves and the body does not: they articulate.
  EXPECT_LT(edge_agreement(m, ev, quiet())[0].similarity, 0.5);
  EXPECT_EQ(merge_bones(m, ev, quiet()).model.skeleton.size(), 2);
}

TEST(SkeletonUpdateMerge, TwoBonesMovingApartDoNotMerge) {
  const ArticulatedModel m = swinging_chain(false);
  Footage footage;
  Flow flow;
  footage_of(m, &footage, &flow);
  const MotionEvidence ev = measure_motion(m, footage, flow, quiet());
  const auto agree = edge_agreement(m, ev, quiet());
  EXPECT_LT(agree[1].similarity, 0.5);
  EXPECT_EQ(merge_bones(m, ev, quiet()).model.skeleton.size(), 3);
}

TEST(SkeletonUpdateMerge, LowerThresholdNeverGivesMoreBones) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 3; ++trial) {
    ArticulatedModel m = chain_model(5, 7);
    for (int t = 0; t < 7; ++t) {
      m.poses[t].translation.x() += 0.02 * t;
      for (int b = 1; b < 5; ++b) m.poses[t].rotations(b, 2) = 0.08 * t * u(rng);
    }
    Footage footage;
    Flow flow;
    footage_of(m, &footage, &flow);
    const MotionEvidence ev = measure_motion(m, footage, flow, quiet());
    int previous = 1 << 30, first = 0;
    std::string counts;
    for (double t_o : {0.999, 0.99, 0.95, 0.90, 0.5, -0.5, -0.999}) {
      SkeletonUpdateOptions o = quiet();
      o.merge_threshold = t_o;
      const int bones = merge_bones(m, ev, o).model.skeleton.size();
      EXPECT_LE(bones, previous) << "t_o " << t_o << " trial " << trial;
      if (previous == 1 << 30) first = bones;
      previous = bones;
      counts += " " + std::to_string(bones);
    }
    EXPECT_LT(previous, first) << "bone counts as t_o falls:" << counts;
  }
}

TEST(SkeletonUpdateMerge, TheWeightedQuantileIsThePlainOneForEqualWeights) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int n = 1; n <= 41; n += 4)
    for (double q : {0.0, 0.1, 0.25, 0.5, 0.9}) {
      std::vector<double> c(n);
      for (double& x : c) x = u(rng);
      std::vector<double> sorted = c;
      std::sort(sorted.begin(), sorted.end());
      // The smallest k whose share of the frames, (k + 1) / n, exceeds q.
      int k = 0;
      while (k + 1 < n && !(k + 1 > q * n)) ++k;
      const double plain = sorted[k];
      EXPECT_EQ(agreement_of(c, q).similarity, plain) << "n " << n << " q " << q;
      EXPECT_EQ(agreement_of(c, q, std::vector<double>(n, 7.5)).similarity, plain);
      EXPECT_EQ(agreement_of(c, q).cosines, sorted);
    }
  // Ten frames, one bad: unweighted, the 10% quantile is the bad frame.
  std::vector<double> c(10, 0.99);
  c[3] = -0.8;
  EXPECT_EQ(agreement_of(c, 0.05).similarity, -0.8);
  EXPECT_EQ(agreement_of(c, 0.1).similarity, 0.99) << "one frame in ten is not more than 10%";
  std::vector<double> w(10, 9.0);
  w[3] = 1.0;  // the bad frame barely moved: it counts for little
  const EdgeAgreement light = agreement_of(c, 0.1, w);
  EXPECT_EQ(light.similarity, 0.99);
  EXPECT_EQ(light.min_similarity, -0.8) << "the minimum is the paper's, unweighted";
  EXPECT_EQ(light.frames, 10);
  EXPECT_EQ(light.weights.front(), 1.0) << "weights follow their cosines into the sorted order";
  w.assign(10, 1.0);
  w[3] = 5.0;  // the bad frame moved most: it decides
  EXPECT_EQ(agreement_of(c, 0.1, w).similarity, -0.8);
  EXPECT_THROW(agreement_of(c, 0.1, std::vector<double>(9, 1.0)), InputError);
  w[3] = 0;
  EXPECT_THROW(agreement_of(c, 0.1, w), InputError);
  EXPECT_EQ(agreement_of({}, 0.1).frames, 0);
}

// Evidence for a chain of two bones over `pairs` frame pairs where each bone moves by
// (x, y) relative to the body (root_flow zero) with unit visible weight and noise 1.
MotionEvidence two_bone_evidence(const std::vector<std::array<double, 4>>& motion) {
  const int P = static_cast<int>(motion.size());
  MotionEvidence ev;
  ev.flow_x = ev.flow_y = ev.root_flow_x = ev.root_flow_y = Eigen::MatrixXd::Zero(P, 2);
  ev.visible_weight = Eigen::MatrixXd::Constant(P, 2, 10.0);
  ev.length_log_ratio = Eigen::MatrixXd::Zero(P, 2);
  ev.length_valid = Eigen::MatrixXi::Zero(P, 2);
  ev.noise = Eigen::VectorXd::Ones(P);
  ev.total_weight = Eigen::VectorXd::Constant(2, 10.0);
  ev.measured = {1, 1};
  for (int t = 0; t < P; ++t) {  // flows are weight-summed: mean flow times visible weight
    ev.flow_x(t, 0) = 10 * motion[t][0];
    ev.flow_y(t, 0) = 10 * motion[t][1];
    ev.flow_x(t, 1) = 10 * motion[t][2];
    ev.flow_y(t, 1) = 10 * motion[t][3];
  }
  return ev;
}

TEST(SkeletonUpdateMerge, FramesCountByHowClearlyTheBonesMove) {
  const ArticulatedModel m = chain_model(2, 2);
  SkeletonUpdateOptions o = quiet();
  // A rigid pair swinging together by 6 pixels in 16 frames; in 4 frames they barely move
  // (1.2 pixels against noise 1) and the flow's noise points them apart.
  std::vector<std::array<double, 4>> together(16, {6, 0, 6, 0.5});
  for (int k = 0; k < 4; ++k) together.push_back({1.2, 0, -1.2, 0.1});
  const MotionEvidence a = two_bone_evidence(together);
  const EdgeAgreement weighted = edge_agreement(m, a, o)[0];
  EXPECT_EQ(weighted.frames, 20);
  EXPECT_GT(weighted.similarity, 0.99);
  EXPECT_NEAR(weighted.weights.back(), 36.25, 1e-9) << "(|(6, 0.5)| pixels / noise 1)^2";
  EXPECT_NEAR(weighted.weights.front(), 1.45, 1e-9) << "|(-1.2, 0.1)|^2";
  EXPECT_EQ(merge_bones(m, a, o).model.skeleton.size(), 1);
  SkeletonUpdateOptions plain = o;
  plain.merge_weight_by_motion = false;
  const EdgeAgreement unweighted = edge_agreement(m, a, plain)[0];
  EXPECT_LT(unweighted.similarity, -0.9) << "unweighted, the still frames veto";
  EXPECT_EQ(unweighted.weights, std::vector<double>(20, 1.0));
  EXPECT_EQ(merge_bones(m, a, plain).model.skeleton.size(), 2);
  // A pair that bends against each other whenever it clearly moves stays two bones, though
  // most of its frames of small motion agree.
  std::vector<std::array<double, 4>> bending(16, {1.2, 0, 1.2, 0});
  for (int k = 0; k < 4; ++k) bending.push_back({6, 0, -3, 5});
  const MotionEvidence b = two_bone_evidence(bending);
  EXPECT_LT(edge_agreement(m, b, o)[0].similarity, 0.0);
  EXPECT_EQ(merge_bones(m, b, o).model.skeleton.size(), 2);
}

// A body with two mirrored legs of two bones each: root, legL, legR, footL, footR.
ArticulatedModel two_legged() {
  Skeleton s;
  testing::add_bone(&s, "root", -1, {0, 0, 0}, {1, 0, 0}, 0.1);
  testing::add_bone(&s, "legL", 0, {1, 0, 0.2}, {1, -1, 0.2}, 0.1);
  testing::add_bone(&s, "legR", 0, {1, 0, -0.2}, {1, -1, -0.2}, 0.1);
  testing::add_bone(&s, "footL", 1, {1, -1, 0.2}, {1, -2, 0.2}, 0.1);
  testing::add_bone(&s, "footR", 2, {1, -1, -0.2}, {1, -2, -0.2}, 0.1);
  ArticulatedModel m = testing::tube_model(s, 0.1, 6, 8, 2);
  m.symmetric_bones = {{1, 2}, {3, 4}};
  return m;
}

TEST(SkeletonUpdateMerge, MirroredEdgesDecideTogether) {
  const ArticulatedModel m = two_legged();
  SkeletonUpdateOptions o;
  o.merge_threshold = 0.95;
  // Edges of bones 1..4; edge c - 1 gets n frames of evidence at similarity v.
  std::vector<EdgeAgreement> a(4);
  auto set = [&](int c, double v, int n) {
    a[c - 1] = agreement_of(std::vector<double>(n, v), o.merge_quantile);
    a[c - 1].parent = m.skeleton.bones[c].parent;
    a[c - 1].child = c;
  };
  set(1, 0.2, 30);
  set(2, 0.2, 30);
  // The left foot moves with its leg in 20 frames; the right one is seen in 2 (hidden
  // behind the left), where it seems not to: it counts for 2 of 22 frames and both merge.
  set(3, 0.99, 20);
  set(4, 0.5, 2);
  EXPECT_EQ(merge_edges(m, a, o), (std::vector<uint8_t>{0, 0, 1, 1}));
  o.symmetric = false;
  EXPECT_EQ(merge_edges(m, a, o), (std::vector<uint8_t>{0, 0, 1, 0}));
  o.symmetric = true;
  // The right foot clearly bends against its leg in 10 frames: neither side merges, though
  // the left alone would.
  set(4, -0.9, 10);
  EXPECT_EQ(merge_edges(m, a, o), (std::vector<uint8_t>{0, 0, 0, 0}));
  // Neither side agrees: neither merges.
  set(3, 0.8, 20);
  set(4, 0.8, 20);
  EXPECT_EQ(merge_edges(m, a, o), (std::vector<uint8_t>{0, 0, 0, 0}));
  // The right foot unseen: the left decides for both.
  set(3, 0.99, 20);
  set(4, 0.0, 0);
  EXPECT_EQ(merge_edges(m, a, o), (std::vector<uint8_t>{0, 0, 1, 1}));
  // And the merged model keeps the legs' symmetry.
  std::vector<int> group = {0, 1, 2, 1, 2};
  const SkeletonEdit e = merge_groups(m, group, o);
  expect_valid(e.model);
  ASSERT_EQ(e.model.symmetric_bones.size(), 1u);
  EXPECT_EQ(e.model.symmetric_bones[0], (std::array<int, 2>{1, 2}));
  // A split keeps it section by section.
  const SkeletonEdit u = upsample_skeleton(m, o);
  EXPECT_EQ(u.model.symmetric_bones.size(), 4u);
}

TEST(SkeletonUpdateMerge, TheWholeUpdateIsMonotoneInTheThreshold) {
  ArticulatedModel m = swinging_chain(true);
  Footage footage;
  Flow flow;
  footage_of(m, &footage, &flow);
  int previous = 1 << 30;
  for (double t_o : {0.999, 0.95, 0.5}) {
    SkeletonUpdateOptions o = quiet();
    o.merge_threshold = t_o;
    o.refit_motion = false;
    const int bones = skeleton_update(m, footage, flow, o).bones_after;
    EXPECT_LE(bones, previous) << "t_o " << t_o;
    previous = bones;
  }
  EXPECT_EQ(previous, 2);
}

// --- new joints where a bone's length varies --------------------------------------------------

// The truth: three unit bones, the last bending against the middle one, rigid between
// its joints (sharp skin weights, as a body is). The model: two bones, the second spanning
// both bent ones, with the soft weights of the Gaussians, fitted to the truth as the
// E-step would.
struct BendScene {
  ArticulatedModel truth, model;
  Footage footage;
  Flow flow;
};

// The last bone flexes by up to `bend` radians and extends again.
BendScene bend_scene(double bend, int T = 10) {
  BendScene s;
  SkinningOptions sharp;
  sharp.length_scale = 0.4;
  s.truth = chain_model(3, T, 0.2, sharp);
  for (int t = 0; t < T; ++t) {
    s.truth.poses[t].translation.x() += 0.03 * t;
    s.truth.poses[t].rotations.row(1) << 0, 0, 0.1 * t;
    s.truth.poses[t].rotations.row(2) << 0, 0, bend * std::sin(M_PI * t / (T - 1));
  }
  footage_of(s.truth, &s.footage, &s.flow);
  Skeleton two = testing::chain_skeleton(2, 0.2);
  two.bones[1].tail = Eigen::Vector3d(3, 0, 0);
  s.model = testing::model_on(two, s.truth.vertices, s.truth.faces, T);
  for (int t = 0; t < T; ++t) {
    s.model.poses[t].translation = s.truth.poses[t].translation;
    s.model.poses[t].rotations.row(1) << 0, 0, 0.1 * t + 0.5 * bend * std::sin(M_PI * t / (T - 1));
  }
  s.model.poses = refit_motion(s.model, posed_frames(s.truth), {});
  return s;
}

TEST(SkeletonUpdateJoints, ABoneThatBendsInTheMiddleGetsAJoint) {
  BendScene s = bend_scene(1.4);
  const MotionEvidence ev = measure_motion(s.model, s.footage, s.flow, quiet());
  const auto var = length_variation(ev, quiet());
  EXPECT_GE(var[1].frames, 6);
  EXPECT_GT(var[1].variation, quiet().length_threshold) << "the bending bone";
  EXPECT_LT(var[0].variation, 0.03) << "the rigid root";
  const SkeletonEdit e = create_joints(s.model, ev, quiet());
  expect_valid(e.model);
  ASSERT_EQ(e.model.skeleton.size(), 3);
  // The new joint is the middle of the bent bone (the paper: the mean of its two joints).
  EXPECT_NEAR(e.model.skeleton.bones[2].head.x(), 2, 1e-9);
  EXPECT_LT(posed_change(e.model, s.model), kExact);
}

TEST(SkeletonUpdateJoints, ABoneTooShortToHalveGetsNoJoint) {
  BendScene s = bend_scene(1.4);
  const MotionEvidence ev = measure_motion(s.model, s.footage, s.flow, quiet());
  // The bending bone is 2 long and the skeleton's extent 3: halves of a third of it.
  const double third = 1.0 / 3.0;
  ASSERT_NEAR(skeleton_extent(s.model.skeleton), 3.0, 1e-9);
  SkeletonUpdateOptions o = quiet();
  o.min_section_length = third + 0.01;
  EXPECT_EQ(create_joints(s.model, ev, o).model.skeleton.size(), 2) << "halves shorter than the floor";
  o.min_section_length = third - 0.01;
  EXPECT_EQ(create_joints(s.model, ev, o).model.skeleton.size(), 3) << "halves just above it";
  o.min_section_length = 0;
  EXPECT_EQ(create_joints(s.model, ev, o).model.skeleton.size(), 3) << "no floor";
}

TEST(SkeletonUpdateJoints, ARigidBoneGetsNoJoint) {
  BendScene s = bend_scene(0.0);
  const MotionEvidence ev = measure_motion(s.model, s.footage, s.flow, quiet());
  const auto var = length_variation(ev, quiet());
  EXPECT_GE(var[1].frames, 6);
  EXPECT_LT(var[1].variation, 0.03);
  EXPECT_LT(var[0].variation, 0.03);
  EXPECT_EQ(create_joints(s.model, ev, quiet()).model.skeleton.size(), 2);
}

TEST(SkeletonUpdateJoints, ASlightBendBelowTheThresholdGetsNoJoint) {
  BendScene s = bend_scene(0.3);
  const MotionEvidence ev = measure_motion(s.model, s.footage, s.flow, quiet());
  const auto var = length_variation(ev, quiet());
  EXPECT_GT(var[1].variation, 0.002) << "it does bend a little";
  EXPECT_LT(var[1].variation, quiet().length_threshold);
  EXPECT_EQ(create_joints(s.model, ev, quiet()).model.skeleton.size(), 2);
}

TEST(SkeletonUpdateJoints, TheMStepGivesTheBendingBoneAJoint) {
  BendScene s = bend_scene(1.4);
  const SkeletonUpdateResult r = skeleton_update(s.model, s.footage, s.flow, quiet());
  expect_valid(r.model);
  EXPECT_EQ(r.bones_after, 3);
  ASSERT_FALSE(r.changes.empty());
  bool joint = false;
  for (const std::string& line : r.changes) joint |= line.rfind("new joint", 0) == 0;
  EXPECT_TRUE(joint);
  // The new joint then lets a fit follow the bend.
  // The M-step keeps the posed mesh as the new weights allow (they blend the new bones
  // differently near their joints); the refit halves what the carried motion left.
  EXPECT_LT(r.pose_change.max, 0.6 * r.pose_change_carried.max);
  EXPECT_LT(r.pose_change.rms, 0.01);
  ArticulatedModel fitted = r.model;
  fitted.poses = refit_motion(r.model, posed_frames(s.truth), {});
  EXPECT_LT(posed_change(fitted, s.truth), 0.5 * posed_change(s.model, s.truth));
}

TEST(SkeletonUpdateJoints, ABoneThatCameOutOfANewJointIsNotCutAgain) {
  BendScene s = bend_scene(1.4);
  const SkeletonUpdateResult first = skeleton_update(s.model, s.footage, s.flow, quiet());
  ASSERT_EQ(first.bones_after, 3);
  // Both sections of the split bone are remembered; the rigid root is not.
  EXPECT_EQ(first.history.jointed.size(), 2u);
  EXPECT_EQ(first.history.jointed.count(s.model.skeleton.bones[1].name), 1u);
  EXPECT_EQ(first.history.jointed.count(s.model.skeleton.bones[0].name), 0u);
  EXPECT_EQ(SkeletonHistory::from_json(first.history.to_json()).jointed, first.history.jointed);
  // The same bending bone, already the product of a joint: left alone, unless asked.
  SkeletonHistory history;
  history.jointed.insert(s.model.skeleton.bones[1].name);
  const SkeletonUpdateResult again = skeleton_update(s.model, s.footage, s.flow, history, quiet());
  EXPECT_EQ(again.bones_after, 2);
  SkeletonUpdateOptions repeat = quiet();
  repeat.split_once = false;
  EXPECT_EQ(skeleton_update(s.model, s.footage, s.flow, history, repeat).bones_after, 3);
}

TEST(SkeletonUpdateJoints, OnlyAReversibleLengthChangeCounts) {
  // Three bones' per-frame log length changes: a drift one way (the flow's bias), a flex and
  // extension, and one slipped frame.
  MotionEvidence ev;
  const int P = 20;
  ev.flow_x = ev.flow_y = ev.visible_weight = Eigen::MatrixXd::Zero(P, 3);
  ev.length_log_ratio = Eigen::MatrixXd::Zero(P, 3);
  ev.length_valid = Eigen::MatrixXi::Ones(P, 3);
  ev.total_weight = Eigen::VectorXd::Ones(3);
  ev.measured.assign(3, 1);
  for (int t = 0; t < P; ++t) {
    ev.length_log_ratio(t, 0) = 0.02;
    ev.length_log_ratio(t, 1) = t < P / 2 ? -0.03 : 0.03;
  }
  ev.length_log_ratio(7, 2) = 2.0;
  const auto var = length_variation(ev, quiet());
  EXPECT_NEAR(var[0].variation, 0, 1e-12);
  EXPECT_GT(var[0].range, 0.4) << "the paper's max - min would count the drift";
  EXPECT_NEAR(var[1].variation, std::expm1(0.3), 1e-9);
  EXPECT_NEAR(var[2].variation, 0, 1e-12);
  EXPECT_NEAR(var[2].range, std::expm1(quiet().length_step_limit), 1e-9);
  EXPECT_EQ(var[1].frames, P);
}

TEST(SkeletonUpdateJoints, JointsLandBetweenTheirBones) {
  ArticulatedModel m = chain_model(3, 2);
  // Move the joints off their places: the vertices put them back.
  m.skeleton.bones[1].head.x() = 1.3;
  m.skeleton.bones[0].tail.x() = 1.3;
  m.skeleton.bones[2].head.x() = 1.8;
  m.skeleton.bones[1].tail.x() = 1.8;
  const JointUpdate j = update_joints(m, {});
  expect_valid(j.edit.model);
  EXPECT_EQ(j.moved, 2);
  const Skeleton& s = j.edit.model.skeleton;
  for (int c = 1; c < 3; ++c) {
    const double lo = m.gaussians.centers(c - 1, 0), hi = m.gaussians.centers(c, 0);
    EXPECT_GT(s.bones[c].head.x(), lo);
    EXPECT_LT(s.bones[c].head.x(), hi);
    EXPECT_NEAR(s.bones[c].head.x(), c, 0.1) << "the weights cross at x = " << c;
    EXPECT_NEAR(s.bones[c].head.y(), 0, 1e-9);
    EXPECT_LT((s.bones[c - 1].tail - s.bones[c].head).norm(), 1e-12) << "lengths from the joints";
  }
  // The leaf reaches the end of its part.
  EXPECT_NEAR(s.bones[2].tail.x(), 3, 1e-9);
  EXPECT_GT(j.max_shift, 0.05);
}

TEST(SkeletonUpdateJoints, AJointSlidesAlongItsBoneToThePatchOfSkinAboveIt) {
  ArticulatedModel m = chain_model(3, 2);
  m.skeleton.bones[1].head.x() = 1.3;
  m.skeleton.bones[0].tail.x() = 1.3;
  // Only the upper half of the skin blends bones 0 and 1: elsewhere each vertex keeps its
  // strongest bone, so the vertices above joint 1 are a patch on one side of the tube.
  int patch = 0;
  for (int n = 0; n < m.num_vertices(); ++n) {
    if (m.vertices(n, 1) > 0.05 && m.weights(n, 0) >= 0.4 && m.weights(n, 1) >= 0.4) ++patch;
    if (m.vertices(n, 1) > 0.05) continue;
    Eigen::Index b;
    m.weights.row(n).maxCoeff(&b);
    m.weights.row(n).setZero();
    m.weights(n, b) = 1;
  }
  ASSERT_GE(patch, 3);
  SkeletonUpdateOptions o = quiet();
  const Bone along = update_joints(m, o).edit.model.skeleton.bones[1];
  EXPECT_NEAR(along.head.x(), 1, 0.1) << "the patch is where the two parts meet";
  EXPECT_NEAR(along.head.y(), 0, 1e-9) << "it stays on its bone, inside the tube";
  EXPECT_NEAR(along.head.z(), 0, 1e-9);
  o.joints_along_edge = false;
  const Bone mean = update_joints(m, o).edit.model.skeleton.bones[1];
  EXPECT_GT(mean.head.y(), 0.1) << "the paper's mean goes to the skin";
}

TEST(SkeletonUpdateJoints, LeavesAimAtTheTipsOfTheirParts) {
  ArticulatedModel m = chain_model(3, 3);
  std::mt19937 rng(5);
  for (int t = 0; t < 3; ++t) m.poses[t] = testing::random_pose(3, rng, 0.6);
  // The leaf's edge leaves its part: from x = 2 up and out of the tube.
  m.skeleton.bones[2].tail = Eigen::Vector3d(2.6, 0.8, 0);
  const ArticulatedModel a = aim_leaves(m, {});
  expect_valid(a);
  const Bone& leaf = a.skeleton.bones[2];
  // The tip: the far end of the tube, near its axis (the last rings, the tube's radius 0.2).
  EXPECT_NEAR(leaf.tail.x(), 3, 0.08);
  EXPECT_NEAR(leaf.tail.y(), 0, 0.02);
  EXPECT_NEAR(leaf.tail.z(), 0, 0.02);
  EXPECT_LE(leaf.tail.x(), 3 + 1e-12) << "inside the part";
  // Only the leaf's tail moved: heads, the other bones, weights and motion stay, and so does
  // every posed mesh.
  for (int b = 0; b < 3; ++b) EXPECT_EQ(a.skeleton.bones[b].head, m.skeleton.bones[b].head);
  for (int b = 0; b < 2; ++b) EXPECT_EQ(a.skeleton.bones[b].tail, m.skeleton.bones[b].tail);
  EXPECT_EQ(a.weights, m.weights);
  EXPECT_LT(posed_change(a, m), kExact);
  // A coarser quantile takes more of the part: the tip moves toward the joint.
  SkeletonUpdateOptions wide;
  wide.leaf_tip_quantile = 0.5;
  EXPECT_LT(aim_leaves(m, wide).skeleton.bones[2].tail.x(), leaf.tail.x() - 0.1);
  SkeletonUpdateOptions bad;
  bad.leaf_tip_quantile = 1;
  EXPECT_THROW(aim_leaves(m, bad), InputError);
}

// --- growth -----------------------------------------------------------------------------------

TEST(SkeletonUpdateGrowth, AnElongatedEndPartIsSplitIntoKSections) {
  for (int k : {2, 3, 4}) {
    ArticulatedModel m = chain_model(2, 3);
    std::mt19937 rng(k);
    for (int t = 0; t < 3; ++t) m.poses[t] = testing::random_pose(2, rng, 0.7);
    SkeletonUpdateOptions o;
    o.growth_sections = k;
    SkeletonHistory history;
    EXPECT_EQ(grow_skeleton(m, &history, o).model.skeleton.size(), 2) << "first seen: recorded";
    ASSERT_TRUE(history.end_extent.count("bone1"));
    EXPECT_NEAR(history.end_extent["bone1"], 1.0, 0.15);
    // The E-step grew the leg to three times its length.
    for (int n = 0; n < m.num_vertices(); ++n)
      if (m.vertices(n, 0) > 1) m.vertices(n, 0) = 1 + 3 * (m.vertices(n, 0) - 1);
    const SkeletonEdit e = grow_skeleton(m, &history, o);
    expect_valid(e.model);
    ASSERT_EQ(e.model.skeleton.size(), 1 + k);
    EXPECT_LT(posed_change(e.model, m), kExact);
    // A chain along the edge, Gaussians at the sections' centroids in order.
    for (int b = 1; b <= k; ++b) {
      EXPECT_EQ(e.model.skeleton.bones[b].parent, b - 1);
      const double centre = e.model.gaussians.centers(b, 0);
      EXPECT_NEAR(centre, 1 + 3 * (b - 0.5) / k, 0.2) << "k " << k << " section " << b;
    }
    // The new leaf's extent is recorded, the old leaf's dropped.
    EXPECT_EQ(history.end_extent.size(), 1u);
    EXPECT_FALSE(history.end_extent.count("bone1"));
  }
}

TEST(SkeletonUpdateGrowth, AnEndPartThatGrewLessThanTwiceStays) {
  ArticulatedModel m = chain_model(2, 2);
  SkeletonHistory history;
  grow_skeleton(m, &history, {});
  for (int n = 0; n < m.num_vertices(); ++n)
    if (m.vertices(n, 0) > 1) m.vertices(n, 0) = 1 + 1.6 * (m.vertices(n, 0) - 1);
  EXPECT_EQ(grow_skeleton(m, &history, {}).model.skeleton.size(), 2);
  const SkeletonHistory back = SkeletonHistory::from_json(history.to_json());
  EXPECT_EQ(back.end_extent, history.end_extent);
  EXPECT_THROW(SkeletonHistory::from_json({{"end_extent", {{"a", -1.0}}}}), InputError);
}

TEST(SkeletonUpdateShift, GaussianCentresMoveToTheirParts) {
  ArticulatedModel m = chain_model(3, 2);
  m.vertices.col(1) = m.vertices.col(1).array() + 0.5;  // the mesh moved up
  const SkeletonEdit e = shift_bones(m, {});
  expect_valid(e.model);
  for (int b = 0; b < 3; ++b) {
    EXPECT_NEAR(e.model.gaussians.centers(b, 1), 0.5, 1e-9);
    EXPECT_NEAR(e.model.gaussians.centers(b, 0), b + 0.5, 0.1);
  }
}

// A body along x (radius 0.4) with a leg hanging from its middle (radius 0.15), the leg
// swinging about its hip while the body moves right. The model's Gaussians, sized from the
// skeleton (the body's bone wider than its tube, as a coarse radius can be), leave the top
// of the leg (below the body's outline) to the body; the footage
// is that of the truth, where the whole leg tube swings with the leg.
struct HipScene {
  ArticulatedModel model;
  Footage footage;
  Flow flow;
  std::vector<int> thigh;  // leg-tube vertices below the body that the body dominates
  std::vector<int> trunk;  // body-tube vertices far from the leg
};
HipScene hip_scene() {
  Skeleton s;
  testing::add_bone(&s, "body", -1, {0, 0, 0}, {2, 0, 0}, 0.7);
  testing::add_bone(&s, "leg", 0, {1, 0, 0}, {1, -1.5, 0}, 0.15);
  Eigen::MatrixXd V(0, 3);
  Eigen::MatrixXi F(0, 3);
  testing::append_tube(s.bones[0].head, s.bones[0].tail, 0.4, 24, 16, &V, &F);
  const int body_vertices = static_cast<int>(V.rows());
  testing::append_tube(s.bones[1].head, s.bones[1].tail, 0.15, 18, 12, &V, &F);
  HipScene h;
  h.model = testing::model_on(s, V, F, 8);
  for (int t = 0; t < 8; ++t) {
    h.model.poses[t].translation.x() += 0.03 * t;
    h.model.poses[t].rotations.row(1) << 0, 0, 0.12 * t;
  }
  ArticulatedModel truth = h.model;
  truth.weights.setZero();
  for (int n = 0; n < truth.num_vertices(); ++n) truth.weights(n, n < body_vertices ? 0 : 1) = 1;
  footage_of(truth, &h.footage, &h.flow);
  const std::vector<int> dominant = dominant_bones(h.model.weights);
  for (int n = 0; n < h.model.num_vertices(); ++n) {
    const double x = h.model.vertices(n, 0), y = h.model.vertices(n, 1);
    if (n >= body_vertices && y < -0.45 && dominant[n] == 0) h.thigh.push_back(n);
    if (n < body_vertices && std::abs(x - 1) > 0.6) h.trunk.push_back(n);
  }
  return h;
}

TEST(SkeletonUpdateShift, ALegsTopThatSwingsWithItIsItsPart) {
  const HipScene h = hip_scene();
  ASSERT_GE(h.thigh.size(), 20u) << "the Gaussians must leave the top of the leg to the body";
  SkeletonUpdateOptions o = quiet();
  const MotionEvidence ev = measure_motion(h.model, h.footage, h.flow, o);
  ASSERT_EQ(static_cast<int>(ev.vertex_part.size()), h.model.num_vertices());
  // Every decided vertex of the thigh follows the leg; the trunk stays with the body.
  int thigh_leg = 0, thigh_decided = 0, trunk_body = 0, trunk_decided = 0;
  for (int n : h.thigh)
    if (ev.vertex_part[n] >= 0) ++thigh_decided, thigh_leg += ev.vertex_part[n] == 1;
  for (int n : h.trunk)
    if (ev.vertex_part[n] >= 0) ++trunk_decided, trunk_body += ev.vertex_part[n] == 0;
  EXPECT_GE(thigh_decided, static_cast<int>(h.thigh.size()) / 3);  // the side facing the camera
  EXPECT_GE(thigh_leg, 0.9 * thigh_decided) << thigh_leg << " of " << thigh_decided;
  EXPECT_GE(trunk_decided, static_cast<int>(h.trunk.size()) / 3);
  EXPECT_EQ(trunk_body, trunk_decided);

  // Shifting moves each Gaussian to the centroid of its motion part: the thigh's vertices
  // count for the leg and no longer for the body.
  const SkeletonEdit by_motion = shift_bones(h.model, o, ev.vertex_part);
  const SkeletonEdit by_weight = shift_bones(h.model, o);
  expect_valid(by_motion.model);
  const std::vector<int> dominant = dominant_bones(h.model.weights);
  for (int b = 0; b < 2; ++b) {
    Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
    int count = 0;
    for (int n = 0; n < h.model.num_vertices(); ++n)
      if ((ev.vertex_part[n] >= 0 ? ev.vertex_part[n] : dominant[n]) == b) {
        c += h.model.vertices.row(n);
        ++count;
      }
    ASSERT_GT(count, 0);
    EXPECT_LT((by_motion.model.gaussians.centers.row(b) - c / count).norm(), 1e-9) << "bone " << b;
  }
  EXPECT_GT(by_motion.model.gaussians.centers(1, 1), by_weight.model.gaussians.centers(1, 1) + 0.02);
  EXPECT_GT(by_motion.model.gaussians.centers(0, 1), by_weight.model.gaussians.centers(0, 1) + 0.005);

  // Off, the evidence decides nothing and shifting is the paper's.
  o.motion_parts = false;
  EXPECT_TRUE(measure_motion(h.model, h.footage, h.flow, o).vertex_part.empty());
  EXPECT_THROW(shift_bones(h.model, o, std::vector<int>(3, 0)), InputError);
}

// --- degenerate inputs ------------------------------------------------------------------------

TEST(SkeletonUpdateDegenerate, ABoneWithNoVerticesIsLeftAlone) {
  ArticulatedModel m = chain_model(3, 4);
  Skeleton s = m.skeleton;
  Bone far;
  far.name = "far";
  far.parent = 2;
  far.head = Eigen::Vector3d(3, 0, 0);
  far.tail = Eigen::Vector3d(40, 0, 0);  // its Gaussian is centred far from every vertex
  far.radius = 0.01;
  s.bones.push_back(far);
  m = testing::model_on(s, m.vertices, m.faces, 4);
  ASSERT_EQ(dominated_vertices(m.weights)[3].size(), 0u);
  Footage footage;
  Flow flow;
  footage_of(m, &footage, &flow);
  const SkeletonUpdateResult r = skeleton_update(m, footage, flow, quiet());
  expect_valid(r.model);
  EXPECT_NEAR(r.model.gaussians.centers(r.model.skeleton.size() - 1, 0),
              m.gaussians.centers(3, 0), 1e-9);
  EXPECT_TRUE(std::isfinite(r.pose_change.max));
}

TEST(SkeletonUpdateDegenerate, ZeroFlowEverywhereChangesNoStructure) {
  ArticulatedModel m = swinging_chain(true);
  Footage footage;
  Flow flow;
  footage_of(m, &footage, &flow);
  for (cv::Mat& f : flow.forward) f.setTo(cv::Scalar(0, 0));
  const SkeletonUpdateResult r = skeleton_update(m, footage, flow, quiet());
  expect_valid(r.model);
  EXPECT_FALSE(r.structure_changed);
  for (const EdgeAgreement& e : r.agreement) EXPECT_EQ(e.frames, 0) << "still frames are no evidence";
  for (const LengthVariation& l : r.length) EXPECT_EQ(l.frames, 0);
}

TEST(SkeletonUpdateDegenerate, OneBoneSkeletonAndOneFrame) {
  ArticulatedModel m = chain_model(1, 3);
  for (int t = 0; t < 3; ++t) m.poses[t].translation.x() += 0.05 * t;
  Footage footage;
  Flow flow;
  footage_of(m, &footage, &flow);
  SkeletonUpdateResult r = skeleton_update(m, footage, flow, SkeletonUpdateOptions{});
  expect_valid(r.model);
  EXPECT_EQ(r.bones_after, 1);
  EXPECT_TRUE(r.agreement.empty());
  EXPECT_FALSE(r.pictures.empty());
  // One frame: no flow at all.
  ArticulatedModel one = m;
  one.poses.resize(1);
  r = skeleton_update(one, Footage{}, Flow{}, quiet());
  expect_valid(r.model);
  // Flow that does not match the frames is the user's error.
  Flow short_flow = flow;
  short_flow.forward.pop_back();
  EXPECT_THROW(skeleton_update(m, footage, short_flow, quiet()), InputError);
}

// --- the driver -------------------------------------------------------------------------------

TEST(SkeletonUpdateDriver, OneMStepMergesRefitsReportsAndDraws) {
  const ArticulatedModel m = swinging_chain(true);
  Footage footage;
  Flow flow;
  footage_of(m, &footage, &flow);
  SkeletonUpdateOptions o;
  o.debug_frames = {0, 5};
  int reports = 0;
  Progress progress([&](const std::string& phase, double, const std::string&) {
    EXPECT_EQ(phase, "skeleton_update");
    ++reports;
  }, nullptr);
  const SkeletonUpdateResult r = skeleton_update(m, footage, flow, o, progress);
  expect_valid(r.model);
  EXPECT_TRUE(r.changed);
  EXPECT_TRUE(r.structure_changed);
  EXPECT_EQ(r.bones_before, 3);
  EXPECT_EQ(r.bones_after, 2);
  EXPECT_FALSE(r.changes.empty());
  EXPECT_GT(reports, 2);
  // The E-step resumes from (nearly) the same posed mesh.
  EXPECT_LE(r.pose_change.max, r.pose_change_carried.max + 1e-12);
  EXPECT_LT(r.pose_change.max, 0.02);
  ASSERT_EQ(r.pictures.size(), 4u);
  for (const DebugPicture& p : r.pictures) {
    EXPECT_EQ(p.image.type(), CV_8UC3);
    EXPECT_EQ(p.image.cols, 320);
    EXPECT_EQ(p.image.rows, 240);
  }
  const nlohmann::json s = r.summary();
  EXPECT_EQ(s["bones_after"], 2);
  EXPECT_EQ(s["edges"].size(), 2u);
  // Converged: a second M-step on its result changes nothing structural.
  const SkeletonUpdateResult again = skeleton_update(r.model, footage, flow, r.history, quiet());
  EXPECT_FALSE(again.structure_changed);
}

// Shifting alone moves no joint, so the skeleton has not changed, but the model has: its
// Gaussians, its weights and its re-fitted motion. The hook must say so, or the fine
// phase would drop them.
TEST(SkeletonUpdateDriver, AShiftAloneChangesTheModelButNotTheSkeleton) {
  const HipScene h = hip_scene();
  SkeletonUpdateOptions o = quiet();
  o.grow = o.merge = o.split = o.joints = false;
  const SkeletonUpdateResult r = skeleton_update(h.model, h.footage, h.flow, o);
  EXPECT_FALSE(r.changed);
  EXPECT_FALSE(r.structure_changed);
  EXPECT_EQ(r.max_joint_shift, 0);
  EXPECT_TRUE(r.model_changed);
  EXPECT_GT((r.model.gaussians.centers - h.model.gaussians.centers).norm(), 0.01);
  EXPECT_EQ(r.summary()["model_changed"], true);
  ArticulatedModel m = h.model;
  const SkeletonStep step = skeleton_update_hook(h.footage, h.flow, o, -1)(m, 0);
  EXPECT_TRUE(step.model_changed);
  EXPECT_FALSE(step.skeleton_changed);  // for the fine phase: the skeleton has settled
  EXPECT_EQ(m.gaussians.centers, r.model.gaussians.centers);
  // With nothing to do, nothing changes.
  o.shift = o.recompute_weights = o.refit_motion = false;
  m = h.model;
  const SkeletonStep none = skeleton_update_hook(h.footage, h.flow, o, -1)(m, 0);
  EXPECT_FALSE(none.model_changed);
  EXPECT_FALSE(none.skeleton_changed);
}

TEST(SkeletonUpdateDriver, TheHookFollowsAlgorithmOnesSchedule) {
  ArticulatedModel m = swinging_chain(true);
  Footage footage;
  Flow flow;
  footage_of(m, &footage, &flow);
  auto last = std::make_shared<SkeletonUpdateResult>();
  const auto hook = skeleton_update_hook(footage, flow, quiet(), 1, last);
  // Adapting: shift, joints, nothing to grow yet; it settles (joints follow the
  // shifted Gaussians' weights, then stay).
  hook(m, 0);
  const SkeletonStep settled = hook(m, 0);
  EXPECT_FALSE(settled.model_changed) << last->summary().dump();
  EXPECT_FALSE(settled.skeleton_changed);
  EXPECT_EQ(m.skeleton.size(), 3);
  const SkeletonStep up = hook(m, 1);
  EXPECT_TRUE(up.model_changed && up.skeleton_changed) << "upsampling";
  EXPECT_EQ(m.skeleton.size(), 6);
  EXPECT_EQ(last->bones_after, 6);
  const SkeletonStep refined = hook(m, 2);
  EXPECT_TRUE(refined.model_changed && refined.skeleton_changed)
      << "refining: the upsampled pieces that move together merge";
  EXPECT_LT(m.skeleton.size(), 6);
  expect_valid(m);
}

TEST(SkeletonUpdateDriver, CanBeCancelled) {
  const ArticulatedModel m = swinging_chain(true);
  Footage footage;
  Flow flow;
  footage_of(m, &footage, &flow);
  auto token = std::make_shared<CancelToken>();
  token->cancel();
  EXPECT_THROW(skeleton_update(m, footage, flow, quiet(), Progress({}, token)), Cancelled);
}

TEST(SkeletonUpdatePictures, BoneRegionsShowEachBonesColour) {
  const ArticulatedModel m = chain_model(3, 1);
  const cv::Mat picture = draw_bone_regions(cv::Mat(), m, 0, 1.0);
  // Along the tube's middle row: the three bones' colours from left to right.
  const int y = m.camera.height / 2 + 5;  // off the bones' lines, on the tube
  std::vector<int> seen;
  for (int x = 0; x < picture.cols; ++x) {
    const cv::Vec3b p = picture.at<cv::Vec3b>(y, x);
    for (int b = 0; b < 3; ++b) {
      const cv::Scalar c = bone_color(b);
      if (p == cv::Vec3b(c[0], c[1], c[2]) && (seen.empty() || seen.back() != b)) seen.push_back(b);
    }
  }
  EXPECT_EQ(seen, (std::vector<int>{0, 1, 2}));
  const cv::Mat skeleton = draw_skeleton(cv::Mat(), m, 0);
  EXPECT_GT(cv::countNonZero(skeleton.reshape(1)), 100);
  EXPECT_THROW(draw_skeleton(cv::Mat(), m, 3), InputError);
}

TEST(SkeletonUpdatePictures, ALegOffTheBodyIsLinkedToIt) {
  // A leg hanging 0.5 below the middle of the body (in the picture's plane): a line joins
  // its joint to the body.
  Skeleton sk;
  testing::add_bone(&sk, "body", -1, {0, 0, 0}, {1, 0, 0}, 0.1);
  testing::add_bone(&sk, "leg", 0, {0.5, 0.5, 0}, {0.5, 1.5, 0}, 0.1);
  const ArticulatedModel m = testing::tube_model(sk, 0.1, 6, 8, 1);
  const cv::Mat picture = draw_skeleton(cv::Mat(), m, 0);
  const std::vector<Eigen::Matrix4d> G = bone_transforms(m.skeleton, m.poses[0]);
  auto at = [&](const Eigen::Vector3d& x) {
    Eigen::Vector2d uv;
    EXPECT_TRUE(project(m.camera, (G[0] * x.homogeneous()).head<3>(), &uv));
    int brightest = 0;  // over the 3x3 pixels around, the line being one pixel wide
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const cv::Vec3b p = picture.at<cv::Vec3b>(static_cast<int>(uv.y()) + dy,
                                                  static_cast<int>(uv.x()) + dx);
        brightest = std::max(brightest, p[0] + p[1] + p[2]);
      }
    return brightest;
  };
  EXPECT_GT(at({0.5, 0.25, 0}), 300);  // halfway between the body and the leg's joint
  EXPECT_LT(at({0.25, 0.25, 0}), 100);  // beside the link: nothing
}

}  // namespace
}  // namespace s3o
