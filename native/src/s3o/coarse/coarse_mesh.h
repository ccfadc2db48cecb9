// The coarse mesh (paper 3.2 and appendix "Coarse Shape Phase"): a round cone (a capsule
// whose two end radii may differ) around every bone of the lifted skeleton, their smooth
// union meshed as one closed 2-manifold surface (CGAL Mesh_3, remesh/implicit_surface.h)
// and resampled to evenly spread vertices (CGAL isotropic remeshing, remesh/remesh.h).
//
// Meshes are libigl-style: V is N x 3 double, F is M x 3 int, counter-clockwise seen
// from outside, in canonical space (coarse/lift.h).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "s3o/coarse/lift.h"
#include "s3o/core/progress.h"
#include "s3o/remesh/remesh.h"

namespace s3o {

// The convex hull of two spheres: centres a, b and radii ra, rb. Cones of one group (one
// bone's chain) join by a plain union, groups by a smooth one.
struct RoundCone {
  Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::Zero();
  double ra = 0, rb = 0;
  int group = 0;
};

struct CoarseMeshOptions {
  // Vertices of the coarse mesh (about; within remesh.count_tolerance).
  int target_vertices = 2000;
  // Smooth union: parts melt into each other over blend * the thinner part's radius, so
  // limbs join the body with a fillet instead of a crease. 0 = a plain union.
  double blend = 0.5;
  // Surface extraction error as a fraction of the thinnest part's radius.
  double accuracy = 0.1;
  unsigned seed = 0;
  RemeshOptions remesh;

  void Check() const;  // throws InputError naming the setting at fault
};

// The round cones between consecutive spheres of every bone's profile (group = bone
// index), so that their union is the lifted medial axis transform.
std::vector<RoundCone> bone_capsules(const LiftedSkeleton& lifted);

// Signed distance to a round cone (negative inside), exact.
double round_cone_sdf(const RoundCone& cone, const Eigen::Vector3d& p);

// The union of round cones (negative inside): plain within a group, smooth across groups
// (`blend` as in CoarseMeshOptions). Cones of one group must be consecutive. Prepared
// once, so that groups far from a query point are skipped (exactly: a group at least
// the blend width beyond the current distance cannot change it).
struct CapsuleUnion {
  struct Group {
    int begin = 0, end = 0;  // cones[begin, end)
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    double bound = 0;        // every point of the group is within this of centre
    double blend_width = 0;  // blend * the group's thinnest radius
  };
  std::vector<RoundCone> cones;
  std::vector<Group> groups;
};
CapsuleUnion make_capsule_union(const std::vector<RoundCone>& cones, double blend);
double capsule_union_sdf(const CapsuleUnion& u, const Eigen::Vector3d& p);
// The same in one call (prepares every time; for tests and single queries).
double capsules_sdf(const std::vector<RoundCone>& cones, const Eigen::Vector3d& p, double blend);

// Meshes the smooth union of `cones` into one watertight 2-manifold with about
// options.target_vertices evenly spread vertices. Throws InputError for no cones or a
// cone with a non-positive or non-finite radius, Error if meshing fails.
void coarse_mesh(const std::vector<RoundCone>& cones, const CoarseMeshOptions& options,
                 Eigen::MatrixXd& V, Eigen::MatrixXi& F, const Progress& progress = {});

}  // namespace s3o
