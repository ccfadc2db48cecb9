#include "s3o/remesh/surface_mesh.h"

#include <CGAL/boost/graph/helpers.h>

namespace s3o {

void surface_mesh_to_arrays(SurfaceMesh mesh, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  mesh.collect_garbage();
  V.resize(mesh.number_of_vertices(), 3);
  for (auto v : mesh.vertices()) {
    const auto& p = mesh.point(v);
    V.row(static_cast<int>(v.idx())) << p.x(), p.y(), p.z();
  }
  F.resize(mesh.number_of_faces(), 3);
  int row = 0;
  for (auto f : mesh.faces()) {
    int k = 0;
    for (auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      if (k < 3) F(row, k) = static_cast<int>(v.idx());
      ++k;
    }
    ++row;
  }
}

}  // namespace s3o
