#include "s3o/remesh/remesh.h"

#include <chrono>
#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include "s3o/core/error.h"
#include "s3o/remesh/implicit_surface.h"

namespace s3o {
namespace {

void unit_sphere(Eigen::MatrixXd& V, Eigen::MatrixXi& F, double size = 0.2) {
  ImplicitSurfaceOptions o;
  o.facet_size = size;
  o.facet_distance = 0.01;
  Eigen::MatrixXd inside(1, 3);
  inside << 0.1, 0, 0;
  mesh_implicit_surface([](const Eigen::Vector3d& p) { return p.norm() - 1.0; }, Eigen::Vector3d::Zero(), 2.0,
                        inside, o, V, F);
}

void tetrahedron(Eigen::MatrixXd& V, Eigen::MatrixXi& F, const Eigen::Vector3d& shift = Eigen::Vector3d::Zero()) {
  V.resize(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  V.rowwise() += shift.transpose();
  F.resize(4, 3);
  F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;  // counter-clockwise from outside
}

TEST(ImplicitSurface, SphereIsWatertightAndOnTheSurface) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  unit_sphere(V, F);
  const MeshReport r = inspect_mesh(V, F);
  EXPECT_TRUE(r.watertight_manifold());
  EXPECT_EQ(r.euler_characteristic, 2);
  EXPECT_GT(r.vertices, 50);
  for (int i = 0; i < V.rows(); ++i) EXPECT_NEAR(V.row(i).norm(), 1.0, 0.01);
  EXPECT_NEAR(r.volume, 4.0 / 3.0 * M_PI, 0.15);
  // The same inputs give the same mesh.
  Eigen::MatrixXd V2;
  Eigen::MatrixXi F2;
  unit_sphere(V2, F2);
  ASSERT_EQ(V.rows(), V2.rows());
  EXPECT_EQ((V - V2).norm(), 0);
  EXPECT_EQ(F, F2);
}

TEST(ImplicitSurface, ThinPartsAreFoundFromTheirInsidePoints) {
  // A ball with a long thin rod: the rod is found because a seed lies in it.
  auto f = [](const Eigen::Vector3d& p) {
    const double ball = p.norm() - 0.5;
    const double t = std::clamp(p.x(), 0.0, 2.0);
    const double rod = (p - Eigen::Vector3d(t, 0, 0)).norm() - 0.04;
    return std::min(ball, rod);
  };
  Eigen::MatrixXd inside(2, 3);
  inside << 0, 0, 0, 1.8, 0, 0;
  ImplicitSurfaceOptions o;
  o.facet_size = 0.1;
  o.facet_distance = 0.004;
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  mesh_implicit_surface(f, Eigen::Vector3d(0.75, 0, 0), 1.6, inside, o, V, F);
  EXPECT_TRUE(inspect_mesh(V, F).watertight_manifold());
  EXPECT_GT(V.col(0).maxCoeff(), 1.95);  // reaches the rod's tip
}

TEST(ImplicitSurface, BadInputsAreErrors) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  Eigen::MatrixXd inside(1, 3);
  inside << 5, 5, 5;  // outside the shape: no seed
  auto sphere = [](const Eigen::Vector3d& p) { return p.norm() - 1.0; };
  EXPECT_THROW(mesh_implicit_surface(sphere, Eigen::Vector3d::Zero(), 2.0, inside, {}, V, F), Error);
  ImplicitSurfaceOptions o;
  o.facet_angle = 40;
  EXPECT_THROW(o.Check(), InputError);
  inside << 0, 0, 0;
  EXPECT_THROW(mesh_implicit_surface(sphere, Eigen::Vector3d::Zero(), -1.0, inside, {}, V, F), InputError);
}

TEST(ImplicitSurface, CancelStopsTheRefinement) {
  auto token = std::make_shared<CancelToken>();
  const Progress progress({}, token);
  ImplicitSurfaceOptions o;
  o.facet_size = 0.004;  // hundreds of thousands of vertices: seconds of work
  o.facet_distance = 0.0001;
  Eigen::MatrixXd inside(1, 3);
  inside << 0, 0, 0;
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  std::thread canceller([&]() {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    token->cancel();
  });
  EXPECT_THROW(mesh_implicit_surface([](const Eigen::Vector3d& p) { return p.norm() - 1.0; }, Eigen::Vector3d::Zero(),
                                     2.0, inside, o, V, F, progress),
               Cancelled);
  canceller.join();
  // Already cancelled: stops at once.
  EXPECT_THROW(mesh_implicit_surface([](const Eigen::Vector3d& p) { return p.norm() - 1.0; }, Eigen::Vector3d::Zero(),
                                     2.0, inside, o, V, F, progress),
               Cancelled);
}

TEST(Remesh, HitsTheTargetCountEvenly) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  unit_sphere(V, F, 0.3);
  for (int target : {300, 2000}) {
    Eigen::MatrixXd V2;
    Eigen::MatrixXi F2;
    remesh(V, F, target, V2, F2);
    const MeshReport r = inspect_mesh(V2, F2);
    EXPECT_TRUE(r.watertight_manifold()) << target;
    EXPECT_EQ(r.euler_characteristic, 2);
    EXPECT_NEAR(r.vertices, target, 0.1 * target);
    // Even: edges within a small range of their mean.
    EXPECT_LT(r.max_edge / r.mean_edge, 2.0);
    EXPECT_GT(r.min_edge / r.mean_edge, 0.3);
    for (int i = 0; i < V2.rows(); ++i) EXPECT_NEAR(V2.row(i).norm(), 1.0, 0.03);
  }
}

TEST(Remesh, RejectsBadMeshes) {
  Eigen::MatrixXd V, V2;
  Eigen::MatrixXi F, F2;
  tetrahedron(V, F);
  Eigen::MatrixXi open = F.topRows(3);
  EXPECT_THROW(remesh(V, open, 100, V2, F2), InputError);
  EXPECT_THROW(remesh(V, F, 5, V2, F2), InputError);
  Eigen::MatrixXi bad = F;
  bad(0, 0) = 17;
  EXPECT_THROW(remesh(V, bad, 100, V2, F2), InputError);
}

TEST(InspectMesh, ReportsDefects) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  tetrahedron(V, F);
  MeshReport r = inspect_mesh(V, F);
  EXPECT_TRUE(r.watertight_manifold());
  EXPECT_EQ(r.euler_characteristic, 2);
  EXPECT_NEAR(r.volume, 1.0 / 6.0, 1e-12);
  // A hole.
  r = inspect_mesh(V, F.topRows(3));
  EXPECT_TRUE(r.polygon_mesh);
  EXPECT_FALSE(r.closed);
  EXPECT_FALSE(r.watertight_manifold());
  // One face flipped: not consistently oriented.
  Eigen::MatrixXi flipped = F;
  std::swap(flipped(0, 1), flipped(0, 2));
  EXPECT_FALSE(inspect_mesh(V, flipped).polygon_mesh);
  // All faces flipped: closed, but inward.
  Eigen::MatrixXi inward = F;
  inward.col(1).swap(inward.col(2));
  r = inspect_mesh(V, inward);
  EXPECT_TRUE(r.closed);
  EXPECT_FALSE(r.outward);
  EXPECT_LT(r.volume, 0);
  // Two pieces.
  Eigen::MatrixXd V2(8, 3);
  Eigen::MatrixXi F2(8, 3);
  Eigen::MatrixXd Vb;
  Eigen::MatrixXi Fb;
  tetrahedron(Vb, Fb, Eigen::Vector3d(3, 0, 0));
  V2 << V, Vb;
  F2 << F, (Fb.array() + 4).matrix();
  r = inspect_mesh(V2, F2);
  EXPECT_EQ(r.components, 2);
  EXPECT_FALSE(r.watertight_manifold());
  // Two pieces through each other intersect.
  tetrahedron(Vb, Fb, Eigen::Vector3d(0.1, 0.1, 0.1));
  V2 << V, Vb;
  EXPECT_TRUE(inspect_mesh(V2, F2).self_intersecting);
  // Garbage indices are reported, not a crash.
  Eigen::MatrixXi garbage = F;
  garbage(2, 2) = -3;
  EXPECT_FALSE(inspect_mesh(V, garbage).polygon_mesh);
}

}  // namespace
}  // namespace s3o
