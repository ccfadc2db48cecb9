// The CGAL surface mesh that remeshing (remesh.h) and surface extraction (implicit_surface.h)
// both work on, and its way back to the (V, F) arrays the rest of the library uses.
#pragma once

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <Eigen/Core>

namespace s3o {

using CgalKernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using SurfaceMesh = CGAL::Surface_mesh<CgalKernel::Point_3>;

// V (N x 3) and F (M x 3, the first three corners of each face) of a triangle mesh. The mesh
// is taken by value because collecting its removed elements renumbers it.
void surface_mesh_to_arrays(SurfaceMesh mesh, Eigen::MatrixXd& V, Eigen::MatrixXi& F);

}  // namespace s3o
