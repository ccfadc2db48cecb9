#include "s3o/coarse/lift.h"

#include <cmath>

#include <Eigen/LU>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/skeleton2d/test_shapes.h"

namespace s3o {
namespace {

const cv::Size kSize(640, 400);

struct Quadruped {
  cv::Mat frame, mask;
  Skeleton2D skeleton;
  Quadruped() {
    frame = testing_shapes::quadruped_frame(kSize);
    mask = testing_shapes::quadruped(kSize);
    skeleton = skeleton2d(mask);
  }
};

TEST(Lift, BranchesOfTheQuadruped) {
  const Quadruped q;
  const auto labels = part_labels(q.mask, q.skeleton);
  const auto branches = skeleton_branches(q.skeleton, q.frame, labels);
  EXPECT_EQ(branches.size(), 6u);  // four legs, head, tail
  for (const auto& b : branches) {
    EXPECT_GT(b.length, 0);
    EXPECT_GT(b.radius, 0);
    EXPECT_NEAR(b.direction.norm(), 1.0, 1e-9);
    EXPECT_EQ(q.skeleton.nodes[b.tip].kind, Skeleton2DNodeKind::kEndpoint);
    EXPECT_EQ(q.skeleton.nodes[b.attachment].kind, Skeleton2DNodeKind::kJunction);
    EXPECT_GT(b.colour.norm(), 0);  // Lab colour of the branch's pixels
  }
  // A single path has no branches.
  cv::Mat ellipse = cv::Mat::zeros(300, 500, CV_8UC1);
  cv::ellipse(ellipse, cv::Point(250, 150), cv::Size(200, 40), 0, 0, 360, 255, cv::FILLED);
  EXPECT_TRUE(skeleton_branches(skeleton2d(ellipse)).empty());
}

TEST(Lift, SymmetricLegsArePaired) {
  const Quadruped q;
  const LiftedSkeleton l = lift_skeleton(q.skeleton, q.frame, q.mask);
  ASSERT_EQ(l.pairs.size(), 2u);
  const double cx = kSize.width / 2.0, torso_bottom = kSize.height * 0.425 + 50;
  int front = 0, hind = 0;
  for (const auto& p : l.pairs) {
    const auto& a = l.branches[p.a];
    const auto& b = l.branches[p.b];
    const Eigen::Vector2d ta = q.skeleton.nodes[a.tip].position, tb = q.skeleton.nodes[b.tip].position;
    // Both tips are feet, on the same end of the body.
    EXPECT_GT(ta.y(), torso_bottom);
    EXPECT_GT(tb.y(), torso_bottom);
    EXPECT_EQ(ta.x() > cx, tb.x() > cx);
    (ta.x() > cx ? front : hind) += 1;
  }
  EXPECT_EQ(front, 1);
  EXPECT_EQ(hind, 1);
  // Their bones sit on opposite sides of the symmetry plane, everything else on it.
  ASSERT_FALSE(l.symmetric_bones.empty());
  std::vector<int> mirrored(l.skeleton.size(), 0);
  for (const auto& [i, j] : l.symmetric_bones) {
    const Bone& a = l.skeleton.bones[i];
    const Bone& b = l.skeleton.bones[j];
    EXPECT_GT(std::abs(a.head.z()), 0.01);
    EXPECT_NEAR(a.head.z(), -b.head.z(), 1e-12);
    EXPECT_NEAR(a.tail.z(), -b.tail.z(), 1e-12);
    EXPECT_EQ(a.name.substr(a.name.size() - 2), ".L");
    EXPECT_EQ(b.name.substr(b.name.size() - 2), ".R");
    mirrored[i] = mirrored[j] = 1;
  }
  for (int i = 0; i < l.skeleton.size(); ++i)
    if (!mirrored[i]) EXPECT_EQ(l.skeleton.bones[i].head.z(), 0) << l.skeleton.bones[i].name;
  // Head and tail differ from the legs and from each other: not paired.
  LiftOptions loose;
  loose.pair_threshold = 0.2;
  EXPECT_LE(lift_skeleton(q.skeleton, q.frame, q.mask, loose).pairs.size(), 2u);
  // Symmetry off: all in the plane.
  LiftOptions flat;
  flat.symmetry = false;
  const LiftedSkeleton f = lift_skeleton(q.skeleton, q.frame, q.mask, flat);
  EXPECT_TRUE(f.pairs.empty());
  for (const auto& b : f.skeleton.bones) EXPECT_EQ(b.head.z(), 0);
}

Skeleton2DBranch branch_with_tip(double x, double y, double length) {
  Skeleton2DBranch b;
  b.tip_position = Eigen::Vector2d(x, y);
  b.length = length;
  return b;
}

TEST(Lift, TheNearBranchOfAPairIsTheLowerAndLonger) {
  // Image y points down: a lower tip and a longer branch both say nearer the camera.
  std::vector<Skeleton2DBranch> branches = {branch_with_tip(100, 200, 80), branch_with_tip(130, 220, 70),
                                            branch_with_tip(300, 210, 60), branch_with_tip(330, 205, 75),
                                            branch_with_tip(400, 210, 80), branch_with_tip(420, 220, 60),
                                            branch_with_tip(500, 150, 50), branch_with_tip(520, 150, 50)};
  std::vector<SymmetricPair> pairs = {{0, 1, 0.1}, {2, 3, 0.2}, {4, 5, 0.3}, {6, 7, 0.4}};
  LiftOptions on;
  on.near_by_image = true;
  EXPECT_EQ(order_pairs_by_depth(branches, &pairs, on), 2);
  EXPECT_EQ(pairs[0].a, 1);  // 20 pixels lower, 10 shorter
  EXPECT_EQ(pairs[0].b, 0);
  EXPECT_EQ(pairs[1].a, 3);  // 5 higher, 15 longer
  EXPECT_EQ(pairs[2].a, 4);  // 10 lower but 20 shorter: the other is nearer
  EXPECT_EQ(pairs[3].a, 6);  // level and as long: as found
  EXPECT_DOUBLE_EQ(pairs[1].dissimilarity, 0.2);
  // Already ordered: nothing to reverse.
  EXPECT_EQ(order_pairs_by_depth(branches, &pairs, on), 0);
  // Off (the default): the pair's first branch stays the near one.
  std::vector<SymmetricPair> as_found = {{0, 1, 0.1}};
  EXPECT_EQ(order_pairs_by_depth(branches, &as_found), 0);
  EXPECT_EQ(as_found[0].a, 0);
  std::vector<SymmetricPair> bad = {{0, 9, 0.1}};
  EXPECT_THROW(order_pairs_by_depth(branches, &bad, on), Error);
}

TEST(Lift, TheNearBranchIsLiftedTowardTheCamera) {
  // Thin legs: the pairs as found have a far leg first.
  const cv::Mat mask = testing_shapes::quadruped(kSize, 0, 1, 5);
  const cv::Mat frame = testing_shapes::quadruped_frame(kSize, 0, 1, 5);
  const Skeleton2D s = skeleton2d(mask);
  LiftOptions on;
  on.near_by_image = true;
  const LiftedSkeleton l = lift_skeleton(s, frame, mask, on);
  ASSERT_EQ(l.pairs.size(), 2u);
  const LiftedSkeleton found = lift_skeleton(s, frame, mask);
  int reversed = 0;
  for (size_t k = 0; k < l.pairs.size(); ++k) {
    const auto& a = l.branches[l.pairs[k].a];
    const auto& b = l.branches[l.pairs[k].b];
    EXPECT_GE(a.tip_position.y() - b.tip_position.y() + a.length - b.length, 0) << "pair " << k;
    reversed += l.pairs[k].a != found.pairs[k].a;
  }
  EXPECT_GT(reversed, 0);  // the shape's first branches are not all the near ones
  // Both lifts count the pairs the image cues reverse, whichever order they took.
  EXPECT_EQ(l.pairs_reversed_by_image, reversed);
  EXPECT_EQ(found.pairs_reversed_by_image, reversed);
  LiftOptions no_symmetry;
  no_symmetry.symmetry = false;
  EXPECT_EQ(lift_skeleton(s, frame, mask, no_symmetry).pairs_reversed_by_image, 0);
  // The near branch's bones are the ones at +z (.L): each pair's .L leaf ends on the same
  // side (in x) of the .R leaf as branch a's tip lies of branch b's.
  for (size_t k = 0; k < l.pairs.size(); ++k) {
    const Bone* leaf[2] = {nullptr, nullptr};  // .L, .R
    for (int i = 0; i < l.skeleton.size(); ++i) {
      const Bone& bone = l.skeleton.bones[i];
      if (bone.name.rfind("pair" + std::to_string(k) + "_", 0) != 0) continue;
      bool has_children = false;
      for (const auto& other : l.skeleton.bones) has_children = has_children || other.parent == i;
      if (!has_children) leaf[bone.name.back() == 'L' ? 0 : 1] = &bone;
    }
    ASSERT_TRUE(leaf[0] && leaf[1]) << "pair " << k;
    EXPECT_GT(leaf[0]->tail.z(), 0);
    EXPECT_LT(leaf[1]->tail.z(), 0);
    const double tips = l.branches[l.pairs[k].a].tip_position.x() - l.branches[l.pairs[k].b].tip_position.x();
    EXPECT_GT(tips * (leaf[0]->tail.x() - leaf[1]->tail.x()), 0) << "pair " << k;
  }
}

TEST(Lift, BonesUnitsAndCamera) {
  const Quadruped q;
  const LiftedSkeleton l = lift_skeleton(q.skeleton, q.frame, q.mask);
  EXPECT_NO_THROW(l.skeleton.Check());
  EXPECT_EQ(l.skeleton.size(), static_cast<int>(q.skeleton.edges.size()));
  EXPECT_EQ(l.bone_edge.size(), q.skeleton.edges.size());
  // The root is the trunk: thick, horizontal, at the origin.
  const Bone& root = l.skeleton.bones[0];
  EXPECT_EQ(root.parent, -1);
  EXPECT_NEAR(root.radius * l.pixels_per_unit, 50, 8);
  EXPECT_NEAR((0.5 * (root.head + root.tail)).norm(), 0, 1e-9);
  // Body length about 1: the mask's width is one unit.
  EXPECT_NEAR(l.pixels_per_unit, q.skeleton.bbox.width, 1e-9);
  double x0 = 1e9, x1 = -1e9;
  ASSERT_EQ(l.profiles.size(), static_cast<size_t>(l.skeleton.size()));
  cv::Mat discs = cv::Mat::zeros(kSize, CV_8UC1);
  for (int i = 0; i < l.skeleton.size(); ++i) {
    const Bone& b = l.skeleton.bones[i];
    const Eigen::MatrixX4d& pr = l.profiles[i];
    ASSERT_GE(pr.rows(), 1);
    for (int k = 0; k < pr.rows(); ++k) {
      x0 = std::min(x0, pr(k, 0) - pr(k, 3));
      x1 = std::max(x1, pr(k, 0) + pr(k, 3));
      EXPECT_GE(pr(k, 3), 0.01);
      EXPECT_EQ(pr(k, 2), b.head.z());  // the profile lies at the bone's side
      // Seen straight on, the spheres are discs over the silhouette.
      // The round cone to the next sphere, as discs along it.
      const int k1 = std::min<int>(k + 1, pr.rows() - 1);
      for (int j = 0; j <= 20; ++j) {
        const Eigen::Vector4d s = pr.row(k).transpose() + (j / 20.0) * (pr.row(k1) - pr.row(k)).transpose();
        const Eigen::Vector2d c = l.camera.project(s.head<3>());
        const double depth = l.camera.t.z() - s.z();
        cv::circle(discs, cv::Point2d(c.x(), c.y()), static_cast<int>(std::lround(s(3) * l.camera.K(0, 0) / depth)), 255,
                   cv::FILLED);
      }
    }
    EXPECT_GT(b.radius, 0);
    // Legs are thinner than the trunk.
    EXPECT_LE(b.radius, root.radius + 1e-9);
  }
  EXPECT_NEAR(x1 - x0, 1.0, 0.1);
  const double inter = cv::countNonZero(discs & q.mask), uni = cv::countNonZero(discs | q.mask);
  EXPECT_GT(inter / uni, 0.9);
  // Image up is canonical +y: the legs' bones end below the trunk, at the feet.
  for (const auto& [i, j] : l.symmetric_bones) {
    EXPECT_LT(l.skeleton.bones[i].tail.y(), root.head.y());
    EXPECT_LT(l.skeleton.bones[j].tail.y(), root.head.y());
  }
  double lowest = 0;
  for (const auto& b : l.skeleton.bones) lowest = std::min(lowest, b.tail.y());
  EXPECT_NEAR(lowest * l.pixels_per_unit, -(160 - 12), 15);  // feet 160 px below the trunk's axis
  // The camera guess sees each bone where the 2D skeleton has it.
  for (int i = 0; i < l.skeleton.size(); ++i) {
    const Bone& b = l.skeleton.bones[i];
    const auto& e = q.skeleton.edges[l.bone_edge[i]];
    const Eigen::Vector2d pa = q.skeleton.nodes[e.a].position, pb = q.skeleton.nodes[e.b].position;
    const Eigen::Vector2d h = l.camera.project(b.head), t = l.camera.project(b.tail);
    EXPECT_LT(std::min((h - pa).norm() + (t - pb).norm(), (h - pb).norm() + (t - pa).norm()), 1e-6) << b.name;
  }
  // The 4 x 4 similarity agrees with project().
  const Eigen::Matrix4d M = l.camera.canonical_to_camera();
  const Eigen::Vector4d X = M * Eigen::Vector4d(0.1, 0.2, 0.05, 1);
  const Eigen::Vector3d uv = l.camera.K * X.head<3>();
  EXPECT_NEAR((uv.head<2>() / uv.z() - l.camera.project(Eigen::Vector3d(0.1, 0.2, 0.05))).norm(), 0, 1e-9);
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);  // a rotation, no mirror
}

TEST(Lift, BlobAndPathAndErrors) {
  cv::Mat disc = cv::Mat::zeros(200, 200, CV_8UC1);
  cv::circle(disc, cv::Point(100, 100), 50, 255, cv::FILLED);
  const LiftedSkeleton b = lift_skeleton(skeleton2d(disc), cv::Mat(), disc);
  ASSERT_EQ(b.skeleton.size(), 1);
  EXPECT_NEAR(b.skeleton.bones[0].radius, 0.5, 0.05);  // radius 50 of a width of 101
  EXPECT_GT((b.skeleton.bones[0].tail - b.skeleton.bones[0].head).norm(), 0);
  cv::Mat ellipse = cv::Mat::zeros(300, 500, CV_8UC1);
  cv::ellipse(ellipse, cv::Point(250, 150), cv::Size(200, 40), 0, 0, 360, 255, cv::FILLED);
  const LiftedSkeleton p = lift_skeleton(skeleton2d(ellipse), cv::Mat(), ellipse);
  EXPECT_GE(p.skeleton.size(), 1);
  EXPECT_NO_THROW(p.skeleton.Check());
  EXPECT_TRUE(p.pairs.empty());
  EXPECT_THROW(lift_skeleton(skeleton2d(disc), cv::Mat(), cv::Mat::zeros(10, 10, CV_8UC1)), InputError);
  EXPECT_THROW(lift_skeleton(skeleton2d(disc), cv::Mat(10, 10, CV_8UC3), disc), InputError);
  LiftOptions o;
  o.half_width = -1;
  EXPECT_THROW(lift_skeleton(skeleton2d(disc), cv::Mat(), disc, o), InputError);
}

}  // namespace
}  // namespace s3o
