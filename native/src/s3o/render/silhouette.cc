#include "s3o/render/silhouette.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include <Eigen/Geometry>

#include "s3o/core/error.h"

namespace s3o {

void SilhouetteOptions::Check() const {
  require(near > 0 && std::isfinite(near), "silhouette near must be positive");
}

void OutlineOptions::Check() const {
  require(band >= 0 && std::isfinite(band), "outline band must be non-negative");
  require(near > 0 && std::isfinite(near), "outline near must be positive");
}

namespace {

void check_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  if (V.rows() > 0 && V.cols() != 3) throw InputError("vertices must be an N x 3 matrix");
  if (F.rows() > 0 && F.cols() != 3)
    throw InputError("faces must be an M x 3 matrix of vertex indices");
  if (!V.allFinite()) throw InputError("the posed mesh has non-finite vertices");
  if (F.rows() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= V.rows()))
    throw InputError("a face refers to a vertex that does not exist");
}

// Clamps before the cast so that far-away projections (a vertex just in front of the
// near plane) never overflow int.
int clamp_to_int(double x, int lo, int hi) {
  if (!(x > lo)) return lo;  // also catches NaN
  if (!(x < hi)) return hi;
  return static_cast<int>(x);
}

// Fills the pixels whose centres lie in the convex polygon (xs, ys), n <= 4 corners.
void fill_convex(const double* xs, const double* ys, int n, cv::Mat& img) {
  double area2 = 0;
  for (int k = 0; k < n; ++k) {
    const int l = (k + 1) % n;
    area2 += xs[k] * ys[l] - xs[l] * ys[k];
  }
  if (!(std::abs(area2) > 1e-12)) return;  // zero-area (or NaN): covers nothing
  double ymin = ys[0], ymax = ys[0];
  for (int k = 1; k < n; ++k) {
    ymin = std::min(ymin, ys[k]);
    ymax = std::max(ymax, ys[k]);
  }
  const int W = img.cols, H = img.rows;
  // Rows whose centre j + 0.5 lies in [ymin, ymax].
  const int j0 = clamp_to_int(std::ceil(ymin - 0.5), 0, H);
  const int j1 = clamp_to_int(std::floor(ymax - 0.5), -1, H - 1);
  for (int j = j0; j <= j1; ++j) {
    const double yc = j + 0.5;
    double xl = std::numeric_limits<double>::infinity(), xr = -xl;
    for (int k = 0; k < n; ++k) {
      const int l = (k + 1) % n;
      const double ya = ys[k], yb = ys[l];
      if (yc < std::min(ya, yb) || yc > std::max(ya, yb)) continue;
      if (ya == yb) {
        xl = std::min({xl, xs[k], xs[l]});
        xr = std::max({xr, xs[k], xs[l]});
        continue;
      }
      const double x = xs[k] + (yc - ya) * (xs[l] - xs[k]) / (yb - ya);
      xl = std::min(xl, x);
      xr = std::max(xr, x);
    }
    if (!(xl <= xr)) continue;
    const int i0 = clamp_to_int(std::ceil(xl - 0.5), 0, W);
    const int i1 = clamp_to_int(std::floor(xr - 0.5), -1, W - 1);
    if (i0 <= i1) std::memset(img.ptr<uint8_t>(j) + i0, 255, i1 - i0 + 1);
  }
}

// Fills the pixels whose centres lie in the triangle: the vertices sorted by y, each row's
// span between the long edge (0 -> 2) and the short edge it crosses (0 -> 1 or 1 -> 2).
// Same coverage as fill_convex (centres inside or on an edge), fewer operations per row.
void fill_triangle(double x0, double y0, double x1, double y1, double x2, double y2,
                   cv::Mat& img) {
  const double area2 = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
  if (!(std::abs(area2) > 1e-12)) return;  // zero-area (or NaN): covers nothing
  if (y1 < y0) std::swap(x0, x1), std::swap(y0, y1);
  if (y2 < y0) std::swap(x0, x2), std::swap(y0, y2);
  if (y2 < y1) std::swap(x1, x2), std::swap(y1, y2);
  const int W = img.cols, H = img.rows;
  const int j0 = clamp_to_int(std::ceil(y0 - 0.5), 0, H);
  const int j1 = clamp_to_int(std::floor(y2 - 0.5), -1, H - 1);
  if (j0 > j1) return;
  // y2 > y0 here (a triangle of no height has no area).
  const double slope_long = (x2 - x0) / (y2 - y0);
  const double slope_top = y1 > y0 ? (x1 - x0) / (y1 - y0) : 0;
  const double slope_bottom = y2 > y1 ? (x2 - x1) / (y2 - y1) : 0;
  for (int j = j0; j <= j1; ++j) {
    const double yc = j + 0.5;
    const double xa = x0 + (yc - y0) * slope_long;
    double xb;
    if (yc < y1)
      xb = x0 + (yc - y0) * slope_top;
    else if (y2 > y1)
      xb = x1 + (yc - y1) * slope_bottom;
    else
      xb = x1;  // flat bottom: the row through it ends at vertex 1
    const double xl = std::min(xa, xb), xr = std::max(xa, xb);
    const int i0 = clamp_to_int(std::ceil(xl - 0.5), 0, W);
    const int i1 = clamp_to_int(std::floor(xr - 0.5), -1, W - 1);
    if (i0 <= i1) std::memset(img.ptr<uint8_t>(j) + i0, 255, i1 - i0 + 1);
  }
}

}  // namespace

void render_silhouette(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                       const PinholeCamera& camera, cv::Mat* out,
                       const SilhouetteOptions& options) {
  options.Check();
  camera.Check();
  check_mesh(V, F);
  out->create(camera.height, camera.width, CV_8UC1);
  out->setTo(0);
  std::vector<uint8_t> in_front;
  // project_vertices counts Z == near as behind; the clipper below handles those faces.
  const Eigen::MatrixXd uv = project_vertices(camera, V, &in_front, options.near);
  for (int f = 0; f < F.rows(); ++f) {
    const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
    if (in_front[a] && in_front[b] && in_front[c]) {
      fill_triangle(uv(a, 0), uv(a, 1), uv(b, 0), uv(b, 1), uv(c, 0), uv(c, 1), *out);
      continue;
    }
    // Sutherland-Hodgman against Z >= near: a triangle becomes at most a quadrilateral.
    const int idx[3] = {a, b, c};
    double xs[4], ys[4];
    int n = 0;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = V.row(idx[k]).transpose();
      const Eigen::Vector3d q = V.row(idx[(k + 1) % 3]).transpose();
      const bool pin = p.z() >= options.near, qin = q.z() >= options.near;
      auto emit = [&](const Eigen::Vector3d& x) {
        const double z = std::max(x.z(), options.near);
        xs[n] = camera.fx * x.x() / z + camera.cx;
        ys[n] = camera.fy * x.y() / z + camera.cy;
        ++n;
      };
      if (pin) emit(p);
      if (pin != qin) emit(p + (options.near - p.z()) / (q.z() - p.z()) * (q - p));
    }
    if (n >= 3) fill_convex(xs, ys, n, *out);
  }
}

cv::Mat render_silhouette(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                          const PinholeCamera& camera, const SilhouetteOptions& options) {
  cv::Mat out;
  render_silhouette(V, F, camera, &out, options);
  return out;
}

std::vector<int> outline_vertices(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                  const PinholeCamera& camera, const cv::Mat& silhouette,
                                  const OutlineOptions& options) {
  options.Check();
  camera.Check();
  check_mesh(V, F);
  const int N = static_cast<int>(V.rows());
  const int M = static_cast<int>(F.rows());
  if (N == 0 || M == 0) return {};
  cv::Mat sil = silhouette;
  if (sil.empty()) {
    SilhouetteOptions so;
    so.near = options.near;
    sil = render_silhouette(V, F, camera, so);
  }
  if (sil.type() != CV_8UC1 || sil.cols != camera.width || sil.rows != camera.height)
    throw InputError("the silhouette must be a CV_8UC1 image of the camera's size");

  // Facing of each face: +1 towards the camera (outward normal against the view ray from
  // the camera centre at the origin), -1 away, 0 degenerate.
  std::vector<int> facing(M, 0);
  for (int f = 0; f < M; ++f) {
    const Eigen::Vector3d p0 = V.row(F(f, 0)).transpose();
    const Eigen::Vector3d e1 = V.row(F(f, 1)).transpose() - p0;
    const Eigen::Vector3d e2 = V.row(F(f, 2)).transpose() - p0;
    const Eigen::Vector3d n = e1.cross(e2);
    if (n.squaredNorm() == 0) continue;
    const double s = n.dot(p0);
    facing[f] = s < 0 ? 1 : (s > 0 ? -1 : 0);
  }
  // Undirected edges as 64-bit keys (smaller index high) with their face, sorted so that
  // the faces of one edge are adjacent.
  std::vector<std::pair<uint64_t, int>> edges;
  edges.reserve(3 * M);
  for (int f = 0; f < M; ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a == b) continue;
      const uint64_t key = (static_cast<uint64_t>(std::min(a, b)) << 32) |
                           static_cast<uint32_t>(std::max(a, b));
      edges.emplace_back(key, f);
    }
  std::sort(edges.begin(), edges.end());
  std::vector<uint8_t> candidate(N, 0);
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    int front = 0, back = 0;
    while (j < edges.size() && edges[j].first == edges[i].first) {
      const int s = facing[edges[j].second];
      front += s > 0;
      back += s < 0;
      ++j;
    }
    if ((front > 0 && back > 0) || front + back == 1) {
      candidate[edges[i].first >> 32] = 1;
      candidate[edges[i].first & 0xFFFFFFFFu] = 1;
    }
    i = j;
  }

  // A candidate is on the outline when a background pixel (or the frame's border) lies
  // within `band` of its pixel, centre to centre.
  const int r = static_cast<int>(std::floor(options.band));
  const double band2 = options.band * options.band;
  auto near_background = [&](int i, int j) {
    for (int dj = -r; dj <= r; ++dj)
      for (int di = -r; di <= r; ++di) {
        if (di * di + dj * dj > band2) continue;
        const int x = i + di, y = j + dj;
        if (x < 0 || y < 0 || x >= sil.cols || y >= sil.rows) return true;
        if (sil.at<uint8_t>(y, x) == 0) return true;
      }
    return false;
  };
  std::vector<int> out;
  for (int n = 0; n < N; ++n) {
    if (!candidate[n]) continue;
    Eigen::Vector2d uv;
    if (!project(camera, V.row(n).transpose(), &uv, options.near)) continue;
    const double fu = std::floor(uv.x()), fv = std::floor(uv.y());
    if (fu < 0 || fv < 0 || fu >= camera.width || fv >= camera.height ||
        near_background(static_cast<int>(fu), static_cast<int>(fv)))
      out.push_back(n);
  }
  return out;
}

}  // namespace s3o
