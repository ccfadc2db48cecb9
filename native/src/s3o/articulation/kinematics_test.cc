#include "s3o/articulation/kinematics.h"

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "s3o/articulation/bundle_export.h"
#include "s3o/articulation/skinning.h"
#include "s3o/articulation/test_skeletons.h"
#include "s3o/articulation/vertex_posing.h"
#include "s3o/core/error.h"

namespace s3o {
namespace {

using testing::random_pose;

Skeleton random_tree(int n, std::mt19937& rng) { return testing::random_skeleton(n, rng); }

Eigen::Vector3d apply(const Eigen::Matrix4d& G, const Eigen::Vector3d& x) {
  return G.topLeftCorner<3, 3>() * x + G.topRightCorner<3, 1>();
}

TEST(ArticulationKinematics, JointsStayTogetherUnderRandomRotations) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Skeleton s = random_tree(12, rng);
    const FramePose pose = random_pose(s.size(), rng);
    const std::vector<Eigen::Matrix4d> G = bone_transforms(s, pose);
    for (int b = 1; b < s.size(); ++b) {
      const Eigen::Vector3d h = s.bones[b].head;
      EXPECT_LT((apply(G[b], h) - apply(G[s.bones[b].parent], h)).norm(), 1e-9);
      EXPECT_LT((G[b].topLeftCorner<3, 3>().transpose() * G[b].topLeftCorner<3, 3>() -
                 Eigen::Matrix3d::Identity()).norm(), 1e-12);
    }
  }
}

TEST(ArticulationKinematics, TemplatedAndDoubleVersionsAgree) {
  std::mt19937 rng(11);
  const Skeleton s = random_tree(9, rng);
  const FramePose pose = random_pose(s.size(), rng);
  const std::vector<Eigen::Matrix4d> G = bone_transforms(s, pose);

  std::vector<const double*> rot(s.size());
  for (int b = 0; b < s.size(); ++b) rot[b] = pose.rotation_block(b);
  std::vector<RigidTransform<double>> Gt(s.size());
  forward_kinematics(s, pose.translation.data(), rot.data(), Gt.data());
  for (int b = 0; b < s.size(); ++b) EXPECT_LT((to_matrix(Gt[b]) - G[b]).norm(), 1e-12);

  // And with Jets (the autodiff path): the value parts agree too.
  using J = ceres::Jet<double, 3>;
  std::vector<J> tj(3), rj(3 * s.size());
  for (int i = 0; i < 3; ++i) tj[i] = J(pose.translation[i], i);
  for (int i = 0; i < 3 * s.size(); ++i) rj[i] = J(pose.rotations.data()[i]);
  std::vector<const J*> rp(s.size());
  for (int b = 0; b < s.size(); ++b) rp[b] = rj.data() + 3 * b;
  std::vector<RigidTransform<J>> Gj(s.size());
  forward_kinematics(s, tj.data(), rp.data(), Gj.data());
  for (int b = 0; b < s.size(); ++b)
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(Gj[b].t[i].a, G[b](i, 3), 1e-12);
      // d t_b / d t_0 is the identity for every bone (the root translation moves all).
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(Gj[b].t[i].v[k], i == k ? 1.0 : 0.0, 1e-12);
    }
}

TEST(ArticulationKinematics, IdentityMotionIsTheIdentity) {
  std::mt19937 rng(5);
  const Skeleton s = random_tree(6, rng);
  const FramePose pose(s.size());
  const std::vector<Eigen::Matrix4d> G = bone_transforms(s, pose);
  for (const auto& g : G) EXPECT_LT((g - Eigen::Matrix4d::Identity()).norm(), 1e-15);
  const GaussianBones gb = gaussian_bones_from_skeleton(s);
  Eigen::MatrixXd V = testing::random_matrix(50, 3, rng);
  const Eigen::MatrixXd W = skinning_weights(V, gb);
  EXPECT_LT((pose_vertices(V, W, G) - V).norm(), 1e-12);
}

TEST(ArticulationKinematics, RigidRootMotionMovesEverythingRigidly) {
  std::mt19937 rng(2);
  const Skeleton s = random_tree(5, rng);
  FramePose pose(s.size());
  pose.rotations.row(0) << 0.3, -0.2, 0.9;
  pose.translation << 1, 2, 3;
  const std::vector<Eigen::Matrix4d> G = bone_transforms(s, pose);
  const Eigen::MatrixXd V = testing::random_matrix(40, 3, rng);
  const Eigen::MatrixXd W = skinning_weights(V, gaussian_bones_from_skeleton(s));
  const Eigen::MatrixXd P = pose_vertices(V, W, G);
  for (int n = 0; n < V.rows(); ++n)
    EXPECT_LT((P.row(n).transpose() - apply(G[0], V.row(n).transpose())).norm(), 1e-12);
}

TEST(ArticulationKinematics, RootPoseReproducesARigidMotion) {
  std::mt19937 rng(23);
  const Skeleton s = random_tree(3, rng);
  for (const Eigen::Vector3d& axis : {Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(0, 0, 1)})
    for (double angle : {0.0, 0.4, 3.0, M_PI}) {
      const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
      const Eigen::Vector3d t(0.1, -0.3, 4);
      const std::vector<Eigen::Matrix4d> G = bone_transforms(s, root_pose(R, t, 3));
      for (const auto& g : G) {
        EXPECT_LT((g.topLeftCorner<3, 3>() - R).norm(), 1e-9) << angle;
        EXPECT_LT((g.topRightCorner<3, 1>() - t).norm(), 1e-9) << angle;
      }
    }
  EXPECT_THROW(root_pose(2 * Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), 3), InputError);
  EXPECT_THROW(root_pose(-Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), 3), InputError);
}

TEST(ArticulationKinematics, VertexPosingMatchesLinearBlendSkinning) {
  std::mt19937 rng(13);
  const Skeleton s = random_tree(10, rng);
  const FramePose pose = random_pose(s.size(), rng);
  const GaussianBones gb = gaussian_bones_from_skeleton(s);
  const Eigen::MatrixXd V = 2 * testing::random_matrix(100, 3, rng);
  const Eigen::MatrixXd W = skinning_weights(V, gb);
  const Eigen::MatrixXd P = pose_vertices(V, W, bone_transforms(s, pose));
  const std::vector<VertexPosing> posing = vertex_posings(s, sparse_skin(W));
  for (int n = 0; n < V.rows(); ++n) {
    const VertexPosing& vp = posing[n];
    ASSERT_EQ(vp.bones()[0], 0);
    std::vector<const double*> rot;
    for (int b : vp.bones()) rot.push_back(pose.rotation_block(b));
    const Eigen::Vector3d x = V.row(n).transpose();
    Eigen::Vector3d y;
    vp(pose.translation.data(), rot.data(), x.data(), y.data());
    EXPECT_LT((y - P.row(n).transpose()).norm(), 1e-12);
  }
}

TEST(ArticulationKinematics, BundleTransformsReproduceTheJointsAndShapesAreChecked) {
  std::mt19937 rng(17);
  const Skeleton s = random_tree(4, rng);
  std::vector<FramePose> poses = {random_pose(s.size(), rng), random_pose(s.size(), rng)};
  const auto G = bundle_bone_transforms(s, poses);
  ASSERT_EQ(G.size(), 2u);
  ASSERT_EQ(G[0].size(), 4u);
  const auto bones = bundle_bones(s);
  for (int t = 0; t < 2; ++t)
    for (int b = 1; b < 4; ++b) {
      const Eigen::Vector4f h(bones[b].head.x(), bones[b].head.y(), bones[b].head.z(), 1);
      EXPECT_LT((G[t][b] * h - G[t][bones[b].parent] * h).norm(), 1e-5);
    }
  EXPECT_EQ(bones[2].name, s.bones[2].name);
  EXPECT_THROW(bone_transforms(s, FramePose(3)), InputError);
  FramePose bad(4);
  bad.translation.x() = std::nan("");
  EXPECT_THROW(bone_transforms(s, bad), InputError);
  EXPECT_THROW(pose_vertices(Eigen::MatrixXd::Zero(3, 3), Eigen::MatrixXd::Zero(2, 4),
                             bone_transforms(s, FramePose(4))),
               InputError);
}

}  // namespace
}  // namespace s3o
