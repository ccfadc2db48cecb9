// Surface extraction: the zero level set of a function meshed into a closed 2-manifold
// triangle mesh by Delaunay refinement (CGAL Mesh_3 on an implicit domain, surface only,
// manifold criteria).
#pragma once

#include <functional>

#include <Eigen/Core>

#include "s3o/core/progress.h"

namespace s3o {

struct ImplicitSurfaceOptions {
  // Largest radius of a triangle's surface Delaunay ball (about its size).
  double facet_size = 0.05;
  // Largest distance between a triangle's circumcentre and the surface.
  double facet_distance = 0.005;
  // Smallest triangle angle, degrees (at most 30 so that refinement ends).
  double facet_angle = 25;
  // Refinement stops here (a guard, not a target).
  int max_vertices = 200000;
  // Seed of CGAL's random choices, for repeatable meshes.
  unsigned seed = 0;

  void Check() const;  // throws InputError naming the setting at fault
};

// Meshes {p : f(p) = 0} where f < 0 inside. The surface must lie inside the ball
// (centre, radius) with f > 0 on the ball's boundary. `inside_points` (K x 3) are points
// with f < 0, one at least in every part of the shape, from which rays find the surface
// so that no thin part is missed. Outputs V (N x 3) and F (M x 3, counter-clockwise seen
// from outside) of the largest connected piece of the surface. Throws Error when no
// surface is found or the result is not a closed 2-manifold, Cancelled when `progress`
// is cancelled (the refinement stops within a few hundredths of a second).
void mesh_implicit_surface(const std::function<double(const Eigen::Vector3d&)>& f,
                           const Eigen::Vector3d& centre, double radius,
                           const Eigen::MatrixXd& inside_points, const ImplicitSurfaceOptions& options,
                           Eigen::MatrixXd& V, Eigen::MatrixXi& F, const Progress& progress = {});

}  // namespace s3o
