#include "s3o/bundle/bundle.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>

#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/core/testing.h"

namespace s3o {

// A small articulated example: a box of vertices along x, two bones in a chain (root from
// x = 0 to 1, child from 1 to 2), the child bending about its head at (1, 0, 0) while the
// whole moves in front of the camera. Joints stay together by construction.
Bundle articulated_example(int frames = 4) {
  Bundle b;
  b.image_width = 320;
  b.image_height = 240;
  b.fps = 24;
  b.bones = {{"root", -1, {0, 0, 0}, {1, 0, 0}}, {"tip", 0, {1, 0, 0}, {2, 0, 0}}};
  const int N = 21 * 4;
  b.canonical_vertices.resize(N, 3);
  b.skin_weights.resize(N, 2);
  for (int i = 0; i < 21; ++i) {
    const float x = 0.1f * i;
    const float w = 1.0f / (1.0f + std::exp(-12.0f * (x - 1.0f)));  // soft joint at x = 1
    const float corners[4][2] = {{-.1f, -.1f}, {.1f, -.1f}, {.1f, .1f}, {-.1f, .1f}};
    for (int c = 0; c < 4; ++c) {
      b.canonical_vertices.row(4 * i + c) << x, corners[c][0], corners[c][1];
      b.skin_weights.row(4 * i + c) << 1 - w, w;
    }
  }
  std::vector<Eigen::Vector3i> faces;
  for (int i = 0; i < 20; ++i)
    for (int c = 0; c < 4; ++c) {
      const int a = 4 * i + c, bb = 4 * i + (c + 1) % 4, a2 = a + 4, b2 = bb + 4;
      faces.push_back({a, bb, b2});
      faces.push_back({a, b2, a2});
    }
  faces.push_back({0, 2, 1});
  faces.push_back({0, 3, 2});
  faces.push_back({80, 81, 82});
  faces.push_back({80, 82, 83});
  b.faces.resize(static_cast<int>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i) b.faces.row(static_cast<int>(i)) = faces[i].transpose();
  for (int t = 0; t < frames; ++t) {
    b.frames.push_back("0000" + std::to_string(t) + ".jpg");
    Eigen::Affine3f root = Eigen::Translation3f(-1 + 0.1f * t, 0, 5) *
                           Eigen::AngleAxisf(0.1f * t, Eigen::Vector3f::UnitY());
    Eigen::Affine3f bend = Eigen::Translation3f(1, 0, 0) *
                           Eigen::AngleAxisf(0.3f * t, Eigen::Vector3f::UnitZ()) *
                           Eigen::Translation3f(-1, 0, 0);
    b.bone_transforms.push_back({root.matrix(), (root * bend).matrix()});
    Eigen::Matrix3f K;
    K << 300, 0, 160, 0, 300, 120, 0, 0, 1;
    b.intrinsics.push_back(K);
  }
  b.posed_vertices = linear_blend_skinning(b.canonical_vertices, b.skin_weights, b.bone_transforms);
  b.settings = {{"test", true}};
  b.phases = {{"coarse_s", 1.5}};
  return b;
}

TEST(Bundle, RoundTrips) {
  testing::TempDir dir;
  const Bundle b = articulated_example();
  write_bundle(dir / "bundle", b);
  const Bundle r = read_bundle(dir / "bundle");
  EXPECT_EQ(r.num_frames(), 4);
  EXPECT_EQ(r.num_bones(), 2);
  EXPECT_EQ(r.bones[1].name, "tip");
  EXPECT_EQ(r.bones[1].parent, 0);
  EXPECT_TRUE(r.canonical_vertices.isApprox(b.canonical_vertices));
  EXPECT_EQ(r.faces, b.faces);
  EXPECT_TRUE(r.bone_transforms[3][1].isApprox(b.bone_transforms[3][1]));
  EXPECT_TRUE(r.posed_vertices[2].isApprox(b.posed_vertices[2]));
  EXPECT_TRUE(r.intrinsics[1].isApprox(b.intrinsics[1]));
  EXPECT_EQ(*r.fps, 24);
  EXPECT_EQ(r.settings["test"], true);
}

TEST(Bundle, PassesTheSharedCheckerStrictly) {
  const std::string checker = std::string(S3O_SHARED_DATA) + "/../tools/check_bundle.py";
  if (!std::filesystem::exists(checker))
    GTEST_SKIP() << "../shared/tools/check_bundle.py is absent on this machine";
  testing::TempDir dir;
  write_bundle(dir / "bundle", articulated_example(6));
  const std::string cmd = "/usr/bin/python3 " + checker + " " + (dir / "bundle") +
                          " --strict-kinematic > " + (dir / "check.txt") + " 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << read_text(dir / "check.txt");
  EXPECT_NE(read_text(dir / "check.txt").find("bundle ok"), std::string::npos);
}

TEST(Bundle, RefusesABundleThatBreaksTheContract) {
  testing::TempDir dir;
  Bundle b = articulated_example();
  b.posed_vertices[1](0, 0) += 0.5f;  // LBS no longer holds
  EXPECT_THROW(write_bundle(dir / "bad", b), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "bad"));
  b = articulated_example();
  b.skin_weights(3, 0) = 0.2f;
  EXPECT_THROW(validate_bundle(b), Error);
  b = articulated_example();
  b.bones[1].parent = 1;
  EXPECT_THROW(validate_bundle(b), Error);
  b = articulated_example();
  b.bones[1].name = "root";
  EXPECT_THROW(validate_bundle(b), Error);
}

TEST(Bundle, ReadingNamesTheBadFile) {
  testing::TempDir dir;
  write_bundle(dir / "bundle", articulated_example());
  std::filesystem::remove(dir / "bundle/skin_weights.npy");
  try {
    read_bundle(dir / "bundle");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("skin_weights.npy"), std::string::npos);
  }
  EXPECT_THROW(read_bundle(dir / "nothing"), InputError);
}

}  // namespace s3o
