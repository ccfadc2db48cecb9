#include "s3o/coarse/coarse_mesh.h"

#include <algorithm>
#include <cmath>

#include "s3o/core/error.h"
#include "s3o/remesh/implicit_surface.h"

namespace s3o {

void CoarseMeshOptions::Check() const {
  require(target_vertices >= 100 && target_vertices <= 1000000,
          "mesh.target_vertices must be between 100 and 1000000");
  require(std::isfinite(blend) && blend >= 0 && blend <= 5, "mesh.blend must be between 0 and 5");
  require(std::isfinite(accuracy) && accuracy >= 0.01 && accuracy <= 1,
          "mesh.accuracy must be between 0.01 and 1 (a fraction of the thinnest radius)");
  remesh.Check();
}

std::vector<RoundCone> bone_capsules(const LiftedSkeleton& lifted) {
  std::vector<RoundCone> cones;
  const auto& bones = lifted.skeleton.bones;
  for (size_t i = 0; i < bones.size(); ++i) {
    Eigen::MatrixX4d profile;
    if (i < lifted.profiles.size() && lifted.profiles[i].rows() > 0) {
      profile = lifted.profiles[i];
    } else {  // no profile: the bone itself with its radius
      profile.resize(2, 4);
      profile << bones[i].head.transpose(), bones[i].radius, bones[i].tail.transpose(), bones[i].radius;
    }
    for (int k = 0; k + 1 < std::max<int>(2, profile.rows()); ++k) {
      const int k1 = std::min<int>(k + 1, profile.rows() - 1);
      RoundCone c;
      c.a = profile.row(k).head<3>().transpose();
      c.b = profile.row(k1).head<3>().transpose();
      c.ra = profile(k, 3);
      c.rb = profile(k1, 3);
      c.group = static_cast<int>(i);
      cones.push_back(c);
    }
  }
  return cones;
}

double round_cone_sdf(const RoundCone& cone, const Eigen::Vector3d& p) {
  const Eigen::Vector3d ab = cone.b - cone.a;
  const double L = ab.norm();
  const double d = cone.ra - cone.rb;
  // One sphere inside the other (or both at one place): the larger sphere is the shape.
  if (L < 1e-12 || std::abs(d) >= L) return std::min((p - cone.a).norm() - cone.ra, (p - cone.b).norm() - cone.rb);
  // In the plane of the axis and p: x along the axis from a, rho away from it. The side
  // is the line tangent to both circles, with normal (sin phi, cos phi), sin phi = d / L;
  // along that line the tangent points are at u = 0 and u = L cos phi.
  const Eigen::Vector3d axis = ab / L;
  const Eigen::Vector3d ap = p - cone.a;
  const double x = ap.dot(axis);
  const double rho = (ap - x * axis).norm();
  const double sin_phi = d / L;
  const double cos_phi = std::sqrt(std::max(0.0, 1 - sin_phi * sin_phi));
  const double u = x * cos_phi - rho * sin_phi;
  if (u < 0) return ap.norm() - cone.ra;
  if (u > L * cos_phi) return (p - cone.b).norm() - cone.rb;
  return x * sin_phi + rho * cos_phi - cone.ra;
}

CapsuleUnion make_capsule_union(const std::vector<RoundCone>& cones, double blend) {
  CapsuleUnion u;
  u.cones = cones;
  for (int i = 0; i < static_cast<int>(cones.size());) {
    int j = i;
    while (j + 1 < static_cast<int>(cones.size()) && cones[j + 1].group == cones[i].group) ++j;
    CapsuleUnion::Group g;
    g.begin = i;
    g.end = j + 1;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
    double r_min = 1e300;
    for (int k = i; k <= j; ++k) {
      lo = lo.cwiseMin(cones[k].a).cwiseMin(cones[k].b);
      hi = hi.cwiseMax(cones[k].a).cwiseMax(cones[k].b);
      r_min = std::min({r_min, cones[k].ra, cones[k].rb});
    }
    g.centre = 0.5 * (lo + hi);
    for (int k = i; k <= j; ++k)
      g.bound = std::max({g.bound, (cones[k].a - g.centre).norm() + cones[k].ra, (cones[k].b - g.centre).norm() + cones[k].rb});
    g.blend_width = blend * r_min;
    u.groups.push_back(g);
    i = j + 1;
  }
  return u;
}

double capsule_union_sdf(const CapsuleUnion& u, const Eigen::Vector3d& p) {
  double total = 1e300;
  bool have_total = false;
  for (const auto& g : u.groups) {
    // The group's distance is at least this: if that is a blend width beyond the total,
    // the smooth minimum below would return the total unchanged.
    const double lower = (p - g.centre).norm() - g.bound;
    if (have_total && lower >= total + g.blend_width) continue;
    double d = 1e300;
    for (int k = g.begin; k < g.end; ++k) d = std::min(d, round_cone_sdf(u.cones[k], p));
    if (!have_total) {
      total = d;
      have_total = true;
    } else if (g.blend_width <= 1e-12) {
      total = std::min(total, d);
    } else {
      // Polynomial smooth minimum: equals min(total, d) once they differ by the width.
      const double k = g.blend_width;
      const double h = std::clamp(0.5 + 0.5 * (d - total) / k, 0.0, 1.0);
      total = d * (1 - h) + total * h - k * h * (1 - h);
    }
  }
  return total;
}

double capsules_sdf(const std::vector<RoundCone>& cones, const Eigen::Vector3d& p, double blend) {
  return capsule_union_sdf(make_capsule_union(cones, blend), p);
}

void coarse_mesh(const std::vector<RoundCone>& cones, const CoarseMeshOptions& options,
                 Eigen::MatrixXd& V, Eigen::MatrixXi& F, const Progress& progress) {
  options.Check();
  if (cones.empty()) throw InputError("the coarse mesh needs at least one bone");
  double r_min = 1e300, r_max = 0, area = 0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  for (const auto& c : cones) {
    if (!c.a.allFinite() || !c.b.allFinite() || !std::isfinite(c.ra) || !std::isfinite(c.rb) || c.ra <= 0 ||
        c.rb <= 0)
      throw InputError("every bone of the coarse mesh needs finite ends and positive radii");
    r_min = std::min({r_min, c.ra, c.rb});
    r_max = std::max({r_max, c.ra, c.rb});
    lo = lo.cwiseMin(c.a).cwiseMin(c.b);
    hi = hi.cwiseMax(c.a).cwiseMax(c.b);
    const double r = 0.5 * (c.ra + c.rb);
    area += 2 * M_PI * r * (c.b - c.a).norm();  // the sides; overlaps count twice
  }
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const double radius = 0.5 * (hi - lo).norm() + 1.5 * r_max * (1 + options.blend) + 1e-6;
  // Seeds: the first, middle and last sphere of every group, so no limb is missed.
  std::vector<Eigen::Vector3d> seeds;
  for (size_t i = 0; i < cones.size();) {
    size_t j = i;
    while (j + 1 < cones.size() && cones[j + 1].group == cones[i].group) ++j;
    seeds.push_back(cones[i].a);
    seeds.push_back(0.5 * (cones[(i + j) / 2].a + cones[(i + j) / 2].b));
    seeds.push_back(cones[j].b);
    i = j + 1;
  }
  Eigen::MatrixXd inside(seeds.size(), 3);
  for (size_t i = 0; i < seeds.size(); ++i) inside.row(i) = seeds[i].transpose();
  const CapsuleUnion field = make_capsule_union(cones, options.blend);
  auto sdf = [&field](const Eigen::Vector3d& p) { return capsule_union_sdf(field, p); };

  progress.report("coarse", 0.0, "meshing the coarse shape");
  ImplicitSurfaceOptions surface;
  // Triangles about the final size, and fine enough near the surface that the thinnest
  // limb is kept round; the remeshing then spreads the vertices evenly.
  area = std::max(area, 4 * M_PI * r_max * r_max);
  surface.facet_size = std::sqrt(2.0 * area / (std::sqrt(3.0) * options.target_vertices));
  surface.facet_size = std::min(surface.facet_size, 2 * r_max);
  surface.facet_distance = options.accuracy * r_min;
  surface.seed = options.seed;
  surface.max_vertices = 50 * options.target_vertices;
  Eigen::MatrixXd V0;
  Eigen::MatrixXi F0;
  mesh_implicit_surface(sdf, centre, radius, inside, surface, V0, F0, progress);
  progress.report("coarse", 0.6, "resampling the coarse mesh evenly");
  remesh(V0, F0, options.target_vertices, V, F, options.remesh);
  progress.report("coarse", 1.0, "coarse mesh done");
}

}  // namespace s3o
