#include "s3o/pipeline/model.h"

#include <gtest/gtest.h>

#include "s3o/core/testing.h"
#include "s3o/pipeline/test_models.h"

namespace s3o {

using testing::chain_model;

TEST(Model, SavesAndLoadsExactly) {
  testing::TempDir dir;
  const ArticulatedModel m = chain_model(3);
  save_model(dir.path(), m);
  const ArticulatedModel r = load_model(dir.path());
  EXPECT_EQ(r.skeleton.size(), 3);
  EXPECT_EQ(r.skeleton.bones[2].name, "tip");
  EXPECT_EQ(r.faces, m.faces);
  EXPECT_EQ(r.vertices, m.vertices);
  EXPECT_EQ(r.weights, m.weights);
  EXPECT_EQ(r.poses[2].rotations, m.poses[2].rotations);
  EXPECT_EQ(r.canonical_frame, 1);
  EXPECT_DOUBLE_EQ(r.camera.fx, 400);
  EXPECT_TRUE(posed_vertices(r, 2).isApprox(posed_vertices(m, 2)));
}

TEST(Model, BundleKeepsJointsTogetherAndSpeaksOriginalPixels) {
  const ArticulatedModel m = chain_model(4);
  Footage footage;
  footage.original_size = cv::Size(640, 360);
  footage.working_size = cv::Size(320, 180);
  footage.scale = 0.5;
  footage.frames.resize(4);
  footage.frame_names = {"a", "b", "c", "d"};
  const Bundle b = make_bundle(m, footage, {{"coarse_s", 1.0}}, {{"x", 1}});
  EXPECT_NO_THROW(validate_bundle(b));
  EXPECT_EQ(b.image_width, 640);
  EXPECT_FLOAT_EQ(b.intrinsics[0](0, 0), 800);  // 400 working px at half size
  EXPECT_FLOAT_EQ(b.intrinsics[0](0, 2), 320);
  EXPECT_EQ(b.extra["canonical_frame"], 1);
  // A child's head maps to the same point under its own and its parent's transform.
  for (int t = 0; t < 4; ++t)
    for (int k = 1; k < 3; ++k) {
      const Eigen::Vector4f h(b.bones[k].head.x(), b.bones[k].head.y(), b.bones[k].head.z(), 1);
      const int p = b.bones[k].parent;
      EXPECT_LT((b.bone_transforms[t][k] * h - b.bone_transforms[t][p] * h).norm(), 1e-5);
    }
}

TEST(Model, MissingFileNamesIt) {
  testing::TempDir dir;
  save_model(dir.path(), chain_model(2));
  std::filesystem::remove(dir / "weights.npy");
  try {
    load_model(dir.path());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("weights.npy"), std::string::npos);
  }
}

}  // namespace s3o
