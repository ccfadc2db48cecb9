#include "s3o/remesh/remesh.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>
#include <vector>

#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/boost/graph/helpers.h>
#include <CGAL/exceptions.h>

#include "s3o/core/error.h"
#include "s3o/remesh/surface_mesh.h"

namespace s3o {

namespace {

using Point = CgalKernel::Point_3;
using Mesh = SurfaceMesh;
namespace PMP = CGAL::Polygon_mesh_processing;

// (V, F) as a polygon soup; false when an index is out of range or a value not finite.
bool to_soup(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, std::vector<Point>& points,
             std::vector<std::vector<std::size_t>>& polygons) {
  if (V.cols() != 3 || F.cols() != 3 || !V.allFinite()) return false;
  points.clear();
  polygons.clear();
  for (int i = 0; i < V.rows(); ++i) points.emplace_back(V(i, 0), V(i, 1), V(i, 2));
  for (int f = 0; f < F.rows(); ++f) {
    std::vector<std::size_t> poly(3);
    for (int k = 0; k < 3; ++k) {
      if (F(f, k) < 0 || F(f, k) >= V.rows()) return false;
      poly[k] = static_cast<std::size_t>(F(f, k));
    }
    polygons.push_back(poly);
  }
  return true;
}

bool to_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, Mesh& mesh) {
  std::vector<Point> points;
  std::vector<std::vector<std::size_t>> polygons;
  if (!to_soup(V, F, points, polygons) || polygons.empty()) return false;
  if (!PMP::is_polygon_soup_a_polygon_mesh(polygons)) return false;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);
  return true;
}

}  // namespace

void RemeshOptions::Check() const {
  require(iterations >= 1 && iterations <= 100, "remesh.iterations must be between 1 and 100");
  require(std::isfinite(count_tolerance) && count_tolerance > 0 && count_tolerance < 1,
          "remesh.count_tolerance must be above 0 and below 1");
  require(max_passes >= 1 && max_passes <= 10, "remesh.max_passes must be between 1 and 10");
  require(max_fold_retries >= 0 && max_fold_retries <= 10, "remesh.max_fold_retries must be between 0 and 10");
  require(std::isfinite(fold_shrink) && fold_shrink > 0.1 && fold_shrink < 1,
          "remesh.fold_shrink must be above 0.1 and below 1");
}

void remesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, int target_vertices,
            Eigen::MatrixXd& V_out, Eigen::MatrixXi& F_out, const RemeshOptions& options) {
  options.Check();
  require(target_vertices >= 20, "the target vertex count of a remeshing must be at least 20");
  Mesh input;
  if (!to_mesh(V, F, input))
    throw InputError("the mesh to remesh is not a consistently oriented 2-manifold triangle mesh");
  if (!CGAL::is_closed(input)) throw InputError("the mesh to remesh has holes (it is not closed)");
  const double area = PMP::area(input);
  if (!(area > 0)) throw InputError("the mesh to remesh has no area");
  // A closed mesh of n vertices has about 2n triangles; equilateral ones of side L have
  // area sqrt(3)/4 L^2 each.
  double L = std::sqrt(2.0 * area / (std::sqrt(3.0) * target_vertices));
  // Edges longer than a thin part is wide can fold it through itself (a leg thinner than
  // L). A result that intersects itself where the input did not is retried with shorter
  // edges, and one that does not is preferred whatever its count.
  auto folds = [](const Mesh& m) {
    try {
      return PMP::does_self_intersect(m);
    } catch (const CGAL::Failure_exception&) {
      return true;  // too degenerate to tell: not known to be clean
    }
  };
  const bool input_clean = !folds(input);
  Mesh best;
  double best_error = 1e300;
  bool best_clean = false;
  for (int pass = 0; pass < options.max_passes + options.max_fold_retries; ++pass) {
    Mesh m = input;
    try {
      PMP::isotropic_remeshing(faces(m), L, m, PMP::parameters::number_of_iterations(options.iterations));
    } catch (const CGAL::Failure_exception& e) {
      throw Error(std::string("remeshing failed inside CGAL (") + e.what() + ")");
    }
    m.collect_garbage();
    const double n = static_cast<double>(m.number_of_vertices());
    const double error = std::abs(n - target_vertices) / target_vertices;
    const bool clean = !input_clean || !folds(m);
    if ((clean && !best_clean) || (clean == best_clean && error < best_error)) {
      best_error = error;
      best_clean = clean;
      best = m;
    }
    if (n < 1) break;
    if (clean) {
      if (error <= options.count_tolerance || pass + 1 >= options.max_passes) break;
      L *= std::sqrt(n / target_vertices);
    } else {
      L *= options.fold_shrink;
    }
  }
  surface_mesh_to_arrays(std::move(best), V_out, F_out);
}

MeshReport inspect_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, bool check_self_intersections) {
  MeshReport r;
  r.vertices = static_cast<int>(V.rows());
  r.faces = static_cast<int>(F.rows());
  std::vector<Point> points;
  std::vector<std::vector<std::size_t>> polygons;
  if (!to_soup(V, F, points, polygons) || polygons.empty()) return r;
  std::set<std::pair<int, int>> edges;
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) edges.insert(std::minmax(F(f, k), F(f, (k + 1) % 3)));
  r.euler_characteristic = r.vertices - static_cast<int>(edges.size()) + r.faces;
  double sum = 0;
  r.min_edge = 1e300;
  for (const auto& [a, b] : edges) {
    const double len = (V.row(a) - V.row(b)).norm();
    r.min_edge = std::min(r.min_edge, len);
    r.max_edge = std::max(r.max_edge, len);
    sum += len;
  }
  r.mean_edge = edges.empty() ? 0 : sum / edges.size();
  if (edges.empty()) r.min_edge = 0;
  r.polygon_mesh = PMP::is_polygon_soup_a_polygon_mesh(polygons);
  if (!r.polygon_mesh) return r;
  try {
    Mesh mesh;
    PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);
    r.closed = CGAL::is_closed(mesh);
    auto component = mesh.add_property_map<Mesh::Face_index, std::size_t>("f:component").first;
    r.components = static_cast<int>(PMP::connected_components(mesh, component));
    r.area = PMP::area(mesh);
    if (r.closed) {
      r.volume = PMP::volume(mesh);
      r.outward = PMP::is_outward_oriented(mesh) && r.volume > 0;
    }
    if (check_self_intersections) r.self_intersecting = PMP::does_self_intersect(mesh);
  } catch (const CGAL::Failure_exception&) {
    // A mesh too degenerate for CGAL's checks is reported as broken.
    r.polygon_mesh = false;
  }
  return r;
}

}  // namespace s3o
