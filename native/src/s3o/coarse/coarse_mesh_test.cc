#include "s3o/coarse/coarse_mesh.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "s3o/core/error.h"
#include "s3o/skeleton2d/test_shapes.h"

namespace s3o {
namespace {

// Distance from p to the union of the spheres swept from (a, ra) to (b, rb): the round
// cone is exactly that union, so outside it this is the signed distance.
double swept_distance(const RoundCone& c, const Eigen::Vector3d& p) {
  double best = 1e300;
  for (int i = 0; i <= 20000; ++i) {
    const double t = i / 20000.0;
    best = std::min(best, (p - ((1 - t) * c.a + t * c.b)).norm() - ((1 - t) * c.ra + t * c.rb));
  }
  return best;
}

TEST(CoarseMesh, RoundConeDistanceIsExact) {
  RoundCone c;
  c.a = Eigen::Vector3d(0, 0, 0);
  c.b = Eigen::Vector3d(1, 0, 0);
  c.ra = 0.3;
  c.rb = 0.1;
  EXPECT_NEAR(round_cone_sdf(c, Eigen::Vector3d(-1, 0, 0)), 0.7, 1e-12);
  EXPECT_NEAR(round_cone_sdf(c, Eigen::Vector3d(2, 0, 0)), 0.9, 1e-12);
  EXPECT_NEAR(round_cone_sdf(c, Eigen::Vector3d(0, 0, 0)), -0.3, 1e-12);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.5, 2.5);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng) * 0.5, u(rng) * 0.5);
    const double d = round_cone_sdf(c, p);
    if (d > 0) EXPECT_NEAR(d, swept_distance(c, p), 1e-4) << p.transpose();
    else EXPECT_LE(swept_distance(c, p), 1e-4);
  }
  // Equal radii: a capsule, distance to the segment minus the radius.
  c.rb = 0.3;
  EXPECT_NEAR(round_cone_sdf(c, Eigen::Vector3d(0.5, 1, 0)), 0.7, 1e-12);
  // One sphere inside the other.
  c.ra = 2;
  EXPECT_NEAR(round_cone_sdf(c, Eigen::Vector3d(0, 3, 0)), 1, 1e-12);
}

TEST(CoarseMesh, SmoothUnionAddsAFilletOnly) {
  RoundCone a, b;
  a.b = Eigen::Vector3d(1, 0, 0);
  a.ra = a.rb = 0.2;
  b.b = Eigen::Vector3d(0, 1, 0);
  b.ra = b.rb = 0.1;
  b.group = 1;
  const std::vector<RoundCone> cones = {a, b};
  // Far from where they meet: the plain union.
  const Eigen::Vector3d far(1.5, 0, 0);
  EXPECT_NEAR(capsules_sdf(cones, far, 0.5), round_cone_sdf(a, far), 1e-12);
  // Where they meet: a little more inside than the plain union, never less.
  const Eigen::Vector3d corner(0.13, 0.23, 0);  // 0.03 from both
  const double plain = std::min(round_cone_sdf(a, corner), round_cone_sdf(b, corner));
  EXPECT_LT(capsules_sdf(cones, corner, 0.5), plain);
  EXPECT_GT(capsules_sdf(cones, corner, 0.5), plain - 0.5 * 0.1 / 4 - 1e-12);
  EXPECT_NEAR(capsules_sdf(cones, corner, 0), plain, 1e-12);
}

// The quadruped's lifted skeleton, as the coarse phase builds it.
LiftedSkeleton quadruped_skeleton() {
  const cv::Size size(640, 400);
  const cv::Mat mask = testing_shapes::quadruped(size);
  return lift_skeleton(skeleton2d(mask), testing_shapes::quadruped_frame(size), mask);
}

std::vector<RoundCone> quadruped_cones() { return bone_capsules(quadruped_skeleton()); }

TEST(CoarseMesh, QuadrupedMeshIsWatertightWithTheRequestedVertices) {
  const auto cones = quadruped_cones();
  for (int target : {2000, 800}) {
    CoarseMeshOptions o;
    o.target_vertices = target;
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    coarse_mesh(cones, o, V, F);
    const MeshReport r = inspect_mesh(V, F);
    EXPECT_TRUE(r.watertight_manifold()) << "closed " << r.closed << " manifold " << r.polygon_mesh
                                         << " outward " << r.outward << " components " << r.components;
    EXPECT_EQ(r.euler_characteristic, 2);  // a tree of capsules has genus 0
    EXPECT_NEAR(r.vertices, target, 0.15 * target);
    // Vertices lie on the smooth union's surface.
    double r_min = 1e9;
    for (const auto& c : cones) r_min = std::min({r_min, c.ra, c.rb});
    const CapsuleUnion field = make_capsule_union(cones, o.blend);
    double worst = 0;
    for (int i = 0; i < V.rows(); ++i) worst = std::max(worst, std::abs(capsule_union_sdf(field, V.row(i).transpose())));
    // Culling far groups changes nothing.
    for (int i = 0; i < V.rows(); i += 7) {
      const Eigen::Vector3d p = V.row(i).transpose() * 1.3;
      CapsuleUnion all = field;
      for (auto& g : all.groups) g.bound = 1e300;  // no group can be skipped
      EXPECT_NEAR(capsule_union_sdf(field, p), capsule_union_sdf(all, p), 1e-12);
    }
    EXPECT_LT(worst, 0.5 * r_min);
    // Every limb's tip has mesh around it: thin legs and the tail are not lost.
    const LiftedSkeleton skeleton = quadruped_skeleton();
    std::vector<int> children(cones.size(), 0);
    for (const auto& b : skeleton.skeleton.bones)
      if (b.parent >= 0) ++children[b.parent];
    for (size_t k = 0; k < cones.size(); ++k) {
      if (children[k] > 0) continue;
      const RoundCone& c = cones[k];
      double nearest = 1e9;
      for (int i = 0; i < V.rows(); ++i) nearest = std::min(nearest, (V.row(i).transpose() - c.b).norm());
      EXPECT_LT(nearest, 1.5 * c.rb + 0.5 * r.mean_edge) << skeleton.skeleton.bones[k].name << " rb " << c.rb << " ra " << c.ra << " len " << (c.b - c.a).norm();
    }
  }
}

TEST(CoarseMesh, ThinMirroredLegsStayJoinedToTheBody) {
  // Legs a tenth as thick as the trunk, mirrored off the plane of symmetry: the mesh is
  // still one piece with every foot in it, and no leg folded through itself (the
  // remeshing's edges are about as long as these legs are thick; RemeshOptions
  // max_fold_retries), whichever leg of a pair is lifted toward the camera.
  const cv::Size size(640, 400);
  const cv::Mat mask = testing_shapes::quadruped(size, 0, 1, 5);
  const Skeleton2D s = skeleton2d(mask);
  ASSERT_EQ(s.num_endpoints(), 6);
  for (const bool near_by_image : {false, true}) {
    SCOPED_TRACE(near_by_image ? "near legs by the image" : "pairs as found");
    LiftOptions lift;
    lift.near_by_image = near_by_image;  // on, a remeshing pass folds a leg here
    const LiftedSkeleton l = lift_skeleton(s, testing_shapes::quadruped_frame(size, 0, 1, 5), mask, lift);
    ASSERT_EQ(l.pairs.size(), 2u);
    CoarseMeshOptions o;
    o.target_vertices = 1500;
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    coarse_mesh(bone_capsules(l), o, V, F);
    const MeshReport r = inspect_mesh(V, F);
    EXPECT_TRUE(r.watertight_manifold()) << "components " << r.components << ", self-intersecting "
                                         << r.self_intersecting;
    for (const auto& [i, j] : l.symmetric_bones)
      for (int b : {i, j}) {
        bool has_children = false;
        for (const auto& bone : l.skeleton.bones) has_children = has_children || bone.parent == b;
        if (has_children) continue;
        double nearest = 1e9;
        for (int v = 0; v < V.rows(); ++v)
          nearest = std::min(nearest, (V.row(v).transpose() - l.skeleton.bones[b].tail).norm());
        EXPECT_LT(nearest, 2 * r.mean_edge) << l.skeleton.bones[b].name;
      }
  }
}

TEST(CoarseMesh, SameInputSameMesh) {
  const auto cones = quadruped_cones();
  CoarseMeshOptions o;
  o.target_vertices = 600;
  Eigen::MatrixXd V1, V2;
  Eigen::MatrixXi F1, F2;
  coarse_mesh(cones, o, V1, F1);
  coarse_mesh(cones, o, V2, F2);
  ASSERT_EQ(V1.rows(), V2.rows());
  EXPECT_EQ((V1 - V2).norm(), 0);
  EXPECT_EQ(F1, F2);
}

TEST(CoarseMesh, BadInputsAreClearErrors) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  EXPECT_THROW(coarse_mesh({}, {}, V, F), InputError);
  RoundCone c;
  c.b = Eigen::Vector3d(1, 0, 0);
  c.ra = 0.1;
  c.rb = -0.1;
  EXPECT_THROW(coarse_mesh({c}, {}, V, F), InputError);
  c.rb = std::nan("");
  EXPECT_THROW(coarse_mesh({c}, {}, V, F), InputError);
  CoarseMeshOptions o;
  o.target_vertices = 10;
  c.rb = 0.1;
  EXPECT_THROW(coarse_mesh({c}, o, V, F), InputError);
  // A single short capsule (a blob's skeleton) meshes fine.
  c.b = Eigen::Vector3d(0.05, 0, 0);
  o = {};
  o.target_vertices = 300;
  coarse_mesh({c}, o, V, F);
  EXPECT_TRUE(inspect_mesh(V, F).watertight_manifold());
}

}  // namespace
}  // namespace s3o
