#include "s3o/remesh/implicit_surface.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <utility>
#include <vector>

#include <CGAL/Labeled_mesh_domain_3.h>
#include <CGAL/Mesh_complex_3_in_triangulation_3.h>
#include <CGAL/Mesh_criteria_3.h>
#include <CGAL/Mesh_triangulation_3.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Random.h>
#include <CGAL/boost/graph/helpers.h>
#include <CGAL/exceptions.h>
#include <CGAL/facets_in_complex_3_to_triangle_mesh.h>
#include <CGAL/refine_mesh_3.h>

#include "s3o/core/error.h"
#include "s3o/remesh/surface_mesh.h"

namespace s3o {

namespace {

using Kernel = CgalKernel;
using FT = Kernel::FT;
using Point = Kernel::Point_3;
using Function = std::function<FT(const Point&)>;
using Domain = CGAL::Labeled_mesh_domain_3<Kernel>;
using Tr = CGAL::Mesh_triangulation_3<Domain, CGAL::Default, CGAL::Sequential_tag>::type;
using C3t3 = CGAL::Mesh_complex_3_in_triangulation_3<Tr>;
using Criteria = CGAL::Mesh_criteria_3<Tr>;

}  // namespace

void ImplicitSurfaceOptions::Check() const {
  require(std::isfinite(facet_size) && facet_size > 0, "implicit_surface.facet_size must be positive");
  require(std::isfinite(facet_distance) && facet_distance > 0,
          "implicit_surface.facet_distance must be positive");
  require(std::isfinite(facet_angle) && facet_angle > 0 && facet_angle <= 30,
          "implicit_surface.facet_angle must be above 0 and at most 30 degrees");
  require(max_vertices >= 10, "implicit_surface.max_vertices must be at least 10");
}

void mesh_implicit_surface(const std::function<double(const Eigen::Vector3d&)>& f,
                           const Eigen::Vector3d& centre, double radius,
                           const Eigen::MatrixXd& inside_points, const ImplicitSurfaceOptions& options,
                           Eigen::MatrixXd& V, Eigen::MatrixXi& F, const Progress& progress) {
  options.Check();
  progress.check();
  require(std::isfinite(radius) && radius > 0 && centre.allFinite(),
          "the bounding ball of an implicit surface must have a finite centre and a positive radius");
  require(inside_points.cols() == 3 && inside_points.rows() > 0,
          "an implicit surface needs at least one inside point (K x 3)");
  namespace params = CGAL::parameters;
  // Mesh_3 draws random numbers from CGAL's default generator (seeded by the clock) and
  // from the domain's own; both get our seed so that a mesh is the same run to run.
  CGAL::get_default_random() = CGAL::Random(options.seed);
  CGAL::Random rng(options.seed);
  const Function fn = [&f](const Point& p) -> FT { return f(Eigen::Vector3d(p.x(), p.y(), p.z())); };
  const Point c(centre.x(), centre.y(), centre.z());
  Domain domain = Domain::create_implicit_mesh_domain(fn, Kernel::Sphere_3(c, radius * radius),
                                                      params::relative_error_bound = 1e-6,
                                                      params::p_rng = &rng);
  const Criteria criteria(params::facet_angle = options.facet_angle, params::facet_size = options.facet_size,
                          params::facet_distance = options.facet_distance);

  // Seeds on the surface: rays from every inside point in 26 directions to the ball's
  // boundary, each giving the first crossing of the surface.
  C3t3 c3t3;
  Tr& tr = c3t3.triangulation();
  const auto weighted = tr.geom_traits().construct_weighted_point_3_object();
  const auto intersect = domain.construct_intersection_object();
  const auto crosses = domain.do_intersect_surface_object();
  int seeds = 0;
  for (int i = 0; i < inside_points.rows(); ++i) {
    const Eigen::Vector3d p = inside_points.row(i).transpose();
    if (!p.allFinite() || (p - centre).norm() >= radius || !(f(p) < 0)) continue;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          if (dx == 0 && dy == 0 && dz == 0) continue;
          const Eigen::Vector3d d = Eigen::Vector3d(dx, dy, dz).normalized();
          // p + s d on the sphere: s^2 + 2 s d.(p - c) + |p - c|^2 - r^2 = 0, s > 0.
          const Eigen::Vector3d pc = p - centre;
          const double b = d.dot(pc);
          const double disc = b * b - (pc.squaredNorm() - radius * radius);
          if (disc <= 0) continue;
          const Eigen::Vector3d q = p + (0.999 * (-b + std::sqrt(disc))) * d;
          const Kernel::Segment_3 segment(Point(p.x(), p.y(), p.z()), Point(q.x(), q.y(), q.z()));
          if (!crosses(segment)) continue;
          const auto hit = intersect(segment);
          if (std::get<2>(hit) != 2) continue;
          const auto v = tr.insert(weighted(std::get<0>(hit)));
          if (v == Tr::Vertex_handle()) continue;
          c3t3.set_dimension(v, 2);
          c3t3.set_index(v, std::get<1>(hit));
          ++seeds;
        }
  }
  if (seeds == 0) throw Error("no surface was found around the inside points of the implicit surface");

  // Mesh_3 polls a stop flag; a watcher sets it when the user cancels.
  std::atomic<bool> stop(false), done(false);
  std::thread watcher;
  if (progress.token())
    watcher = std::thread([&]() {
      while (!done.load()) {
        if (progress.cancelled()) {
          stop.store(true);
          return;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    });
  auto finish = [&]() {
    done.store(true);
    if (watcher.joinable()) watcher.join();
  };
  try {
    CGAL::refine_mesh_3(c3t3, domain, criteria, params::no_perturb(), params::no_exude(), params::manifold(),
                        params::mesh_3_options(params::maximal_number_of_vertices =
                                                   static_cast<std::size_t>(options.max_vertices),
                                               params::pointer_to_stop_atomic_boolean = &stop));
  } catch (const CGAL::Failure_exception& e) {
    finish();
    throw Error(std::string("meshing the surface failed inside CGAL (") + e.what() + ")");
  } catch (...) {
    finish();
    throw;
  }
  finish();
  if (stop.load()) throw Cancelled();
  if (c3t3.number_of_facets_in_complex() == 0) throw Error("meshing the implicit surface gave no triangles");
  SurfaceMesh mesh;
  CGAL::facets_in_complex_3_to_triangle_mesh(c3t3, mesh);
  if (!CGAL::is_closed(mesh))
    throw Error("meshing the implicit surface gave a surface with holes; try a smaller facet size");
  // A shape in several pieces (parts that do not touch) keeps its largest piece.
  CGAL::Polygon_mesh_processing::keep_largest_connected_components(mesh, 1);
  if (!CGAL::Polygon_mesh_processing::is_outward_oriented(mesh))
    CGAL::Polygon_mesh_processing::reverse_face_orientations(mesh);
  surface_mesh_to_arrays(std::move(mesh), V, F);
}

}  // namespace s3o
