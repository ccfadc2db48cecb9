#include "s3o/articulation/bundle_export.h"

#include <cstdlib>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "s3o/articulation/skinning.h"
#include "s3o/articulation/test_skeletons.h"
#include "s3o/core/testing.h"
#include "s3o/render/camera.h"
#include "s3o/render/test_meshes.h"

namespace s3o {
namespace {

// The articulated model, written as a bundle, passes the contract: LBS reproduces the
// posed vertices (validate_bundle) and joints never come apart (check_bundle.py
// --strict-kinematic, when the shared tools are there).
TEST(ArticulationBundleExport, ABundleOfTheModelPassesTheChecker) {
  std::mt19937 rng(29);
  const Skeleton s = testing::chain_skeleton(4, 0.3);
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  testing::uv_sphere(8, 16, 0.5, Eigen::Vector3d(2, 0, 0), &V, &F);
  V.col(0) = (V.col(0).array() - 2) * 4 + 2;  // stretched along the chain
  const Eigen::MatrixXd W = skinning_weights(V, gaussian_bones_from_skeleton(s));
  const int T = 4;
  std::vector<FramePose> poses;
  for (int t = 0; t < T; ++t) poses.push_back(testing::random_pose(s.size(), rng, 0.6));

  Bundle b;
  b.image_width = 320;
  b.image_height = 240;
  for (int t = 0; t < T; ++t) b.frames.push_back("f" + std::to_string(t) + ".png");
  b.bones = bundle_bones(s);
  b.canonical_vertices = to_bundle_matrix(V);
  b.faces = F;
  b.skin_weights = to_bundle_matrix(W);
  b.bone_transforms = bundle_bone_transforms(s, poses);
  const PinholeCamera camera = PinholeCamera::from_focal(200, 160, 120);
  for (int t = 0; t < T; ++t) {
    b.posed_vertices.push_back(to_bundle_matrix(pose_vertices(V, W, bone_transforms(s, poses[t]))));
    b.intrinsics.push_back(bundle_intrinsics(camera, 0.5));
  }
  EXPECT_NO_THROW(validate_bundle(b));

  const std::string checker = std::string(S3O_SHARED_DATA) + "/../tools/check_bundle.py";
  if (!std::filesystem::exists(checker)) GTEST_SKIP() << "no " << checker << " to run";
  testing::TempDir dir;
  const std::string out = dir / "bundle";
  write_bundle(out, b);
  const std::string cmd = "/usr/bin/python3 " + checker + " " + out + " --strict-kinematic > " +
                          (dir / "log.txt") + " 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << "see " << (dir / "log.txt");
}

}  // namespace
}  // namespace s3o
