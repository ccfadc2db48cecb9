#include "s3o/coarse/lift.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"

namespace s3o {

void LiftOptions::Check() const {
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  require(in(half_width, 0, 10), "lift.half_width must be between 0 and 10 (a fraction of the body radius)");
  require(in(pair_threshold, 0, 100), "lift.pair_threshold must be between 0 and 100");
  require(in(weight_attachment, 0, 100) && in(weight_length, 0, 100) && in(weight_radius, 0, 100) &&
              in(weight_direction, 0, 100) && in(weight_colour, 0, 100),
          "lift.weight_* must each be between 0 and 100");
  require(in(colour_scale, 1e-3, 1000), "lift.colour_scale must be between 0.001 and 1000");
  require(in(focal, 0, 1e6), "lift.focal must be 0 (automatic) or a focal length in pixels up to 1e6");
  require(in(min_radius, 1e-4, 1), "lift.min_radius must be between 0.0001 and 1 (canonical units)");
  require(in(profile_step, 0.05, 10), "lift.profile_step must be between 0.05 and 10 (a fraction of the radius)");
}

Eigen::Matrix4d CameraGuess::canonical_to_camera() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * R;
  m.topRightCorner<3, 1>() = t;
  return m;
}

Eigen::Vector2d CameraGuess::project(const Eigen::Vector3d& canonical) const {
  const Eigen::Vector3d x = scale * R * canonical + t;
  const Eigen::Vector3d p = K * x;
  const double z = std::max(p.z(), 1e-12);  // a point behind the camera has no image
  return Eigen::Vector2d(p.x() / z, p.y() / z);
}

namespace {

// Whether the disc at p (radius r) lies inside the disc of junction node n: such stretches
// of a limb's medial axis measure the trunk it leaves, not the limb.
bool inside_junction(const Skeleton2DNode& n, const Eigen::Vector2d& p, double r) {
  return n.kind == Skeleton2DNodeKind::kJunction && (p - n.position).norm() + r <= 1.05 * n.radius;
}

// Median distance to the background along an edge, away from the discs of its junctions
// (the median, because where two limbs part the silhouette widens between them).
double limb_radius(const Skeleton2D& s, const Skeleton2DEdge& e) {
  std::vector<double> r;
  for (int i = 0; i < e.path.rows(); ++i) {
    const Eigen::Vector2d p = e.path.row(i).transpose();
    if (inside_junction(s.nodes[e.a], p, e.radii[i]) || inside_junction(s.nodes[e.b], p, e.radii[i])) continue;
    r.push_back(e.radii[i]);
  }
  if (r.empty())
    for (int i = 0; i < e.radii.size(); ++i) r.push_back(e.radii[i]);
  if (r.empty()) return std::max(0.5 * (s.nodes[e.a].radius + s.nodes[e.b].radius), 0.5);
  std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
  return r[r.size() / 2];
}

}  // namespace

std::vector<Skeleton2DBranch> skeleton_branches(const Skeleton2D& skeleton, const cv::Mat& frame,
                                                const cv::Mat& labels) {
  std::vector<Skeleton2DBranch> branches;
  const auto inc = skeleton.incidence();
  const int N = static_cast<int>(skeleton.nodes.size());
  for (int t = 0; t < N; ++t) {
    if (inc[t].size() != 1) continue;
    std::vector<int> chain;
    int cur = t, e = inc[t][0];
    int next = -1;
    for (;;) {
      chain.push_back(e);
      next = skeleton.edges[e].a == cur ? skeleton.edges[e].b : skeleton.edges[e].a;
      if (inc[next].size() != 2) break;
      e = inc[next][0] == e ? inc[next][1] : inc[next][0];
      cur = next;
    }
    if (inc[next].size() < 3) continue;  // a single path has no branches
    Skeleton2DBranch b;
    b.edges.assign(chain.rbegin(), chain.rend());
    b.attachment = next;
    b.tip = t;
    b.base = skeleton.nodes[next].position;
    double weight = 0;
    for (int edge : b.edges) {
      const Skeleton2DEdge& ed = skeleton.edges[edge];
      b.length += ed.length;
      const double w = std::max(ed.length, 1e-6);
      b.radius += w * limb_radius(skeleton, ed);
      weight += w;
    }
    b.radius /= std::max(weight, 1e-12);
    b.tip_position = skeleton.nodes[t].position;
    const Eigen::Vector2d d = b.tip_position - b.base;
    if (d.norm() > 1e-9) b.direction = d.normalized();
    branches.push_back(b);
  }
  if (!frame.empty() && !labels.empty()) {
    if (frame.type() != CV_8UC3 || labels.type() != CV_32SC1 || frame.size() != labels.size() ||
        frame.size() != skeleton.image_size)
      throw InputError("the frame and part labels must be 8-bit colour and 32-bit labels of the skeleton's size");
    cv::Mat lab;
    frame.convertTo(lab, CV_32FC3, 1.0 / 255.0);
    cv::cvtColor(lab, lab, cv::COLOR_BGR2Lab);
    const int E = static_cast<int>(skeleton.edges.size());
    std::vector<Eigen::Vector3d> sum(E + 1, Eigen::Vector3d::Zero());
    std::vector<double> count(E + 1, 0);
    for (int y = 0; y < lab.rows; ++y) {
      const int* l = labels.ptr<int>(y);
      const cv::Vec3f* c = lab.ptr<cv::Vec3f>(y);
      for (int x = 0; x < lab.cols; ++x) {
        if (l[x] <= 0 || l[x] > E) continue;
        sum[l[x]] += Eigen::Vector3d(c[x][0], c[x][1], c[x][2]);
        count[l[x]] += 1;
      }
    }
    for (auto& b : branches) {
      Eigen::Vector3d s = Eigen::Vector3d::Zero();
      double n = 0;
      for (int e : b.edges) { s += sum[e + 1]; n += count[e + 1]; }
      if (n > 0) b.colour = s / n;
    }
  }
  return branches;
}

std::vector<SymmetricPair> find_symmetric_pairs(const std::vector<Skeleton2DBranch>& branches,
                                                double body_radius, const LiftOptions& options) {
  options.Check();
  const double R = std::max(body_radius, 1e-6);
  auto rel = [](double x, double y) { return std::abs(x - y) / std::max({x, y, 1e-12}); };
  std::vector<SymmetricPair> all;
  const int n = static_cast<int>(branches.size());
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const auto& a = branches[i];
      const auto& b = branches[j];
      const double d = options.weight_attachment * (a.base - b.base).norm() / R +
                       options.weight_length * rel(a.length, b.length) +
                       options.weight_radius * rel(a.radius, b.radius) +
                       options.weight_direction * (1 - a.direction.dot(b.direction)) +
                       options.weight_colour * (a.colour - b.colour).norm() / options.colour_scale;
      if (d < options.pair_threshold) all.push_back({i, j, d});
    }
  std::stable_sort(all.begin(), all.end(), [](const SymmetricPair& x, const SymmetricPair& y) {
    return x.dissimilarity < y.dissimilarity;
  });
  std::vector<SymmetricPair> pairs;
  std::vector<int> used(n, 0);
  for (const auto& p : all) {
    if (used[p.a] || used[p.b]) continue;
    used[p.a] = used[p.b] = 1;
    pairs.push_back(p);
  }
  return pairs;
}

int order_pairs_by_depth(const std::vector<Skeleton2DBranch>& branches, std::vector<SymmetricPair>* pairs,
                         const LiftOptions& options) {
  options.Check();
  if (!options.near_by_image) return 0;
  const int n = static_cast<int>(branches.size());
  int reversed = 0;
  for (SymmetricPair& p : *pairs) {
    if (p.a < 0 || p.a >= n || p.b < 0 || p.b >= n)
      throw Error("order_pairs_by_depth: a pair names a branch that is not one of the " + std::to_string(n));
    const Skeleton2DBranch &a = branches[p.a], &b = branches[p.b];
    const double lower = b.tip_position.y() - a.tip_position.y();  // image y points down
    const double mean_length = 0.5 * (a.length + b.length);
    if (mean_length > 0 && (lower + b.length - a.length) / mean_length > 0) {
      std::swap(p.a, p.b);
      ++reversed;
    }
  }
  return reversed;
}

LiftedSkeleton lift_skeleton(const Skeleton2D& skeleton, const cv::Mat& frame, const cv::Mat& mask,
                             const LiftOptions& options) {
  options.Check();
  if (skeleton.nodes.empty()) throw InputError("the 2D skeleton to lift is empty");
  if (mask.empty() || mask.type() != CV_8UC1 || mask.size() != skeleton.image_size)
    throw InputError("the canonical frame's mask must be 8-bit single-channel of the skeleton's size");
  if (!frame.empty() && (frame.type() != CV_8UC3 || frame.size() != skeleton.image_size))
    throw InputError("the canonical frame must be 8-bit colour of the skeleton's size");

  LiftedSkeleton out;
  const double P = std::max(1.0, static_cast<double>(skeleton.bbox.width));
  out.pixels_per_unit = P;
  const cv::Mat labels = part_labels(mask, skeleton);
  out.branches = skeleton_branches(skeleton, frame, labels);
  if (options.symmetry) {
    out.pairs = find_symmetric_pairs(out.branches, skeleton.body_radius, options);
    // Counted whichever order is asked for: the pipeline lifts again the other way only
    // when the two orders differ (pipeline/phases.h, lift_hypotheses).
    LiftOptions by_image = options;
    by_image.near_by_image = true;
    std::vector<SymmetricPair> reordered = out.pairs;
    out.pairs_reversed_by_image = order_pairs_by_depth(out.branches, &reordered, by_image);
    if (options.near_by_image) out.pairs = reordered;
  }

  const int E = static_cast<int>(skeleton.edges.size());
  auto floor_r = [&](double pixels) { return std::max(options.min_radius, pixels / P); };
  const double W = skeleton.image_size.width, H = skeleton.image_size.height;
  const double f = options.focal > 0 ? options.focal : std::max(W, H);
  auto set_camera = [&]() {
    out.camera.K << f, 0, 0.5 * W, 0, f, 0.5 * H, 0, 0, 1;
    out.camera.scale = 1;
    // Canonical y is up and z toward the camera; OpenCV's camera has y down, z forward.
    out.camera.R = Eigen::Vector3d(1, -1, -1).asDiagonal();
    // At depth f / P one canonical unit spans P pixels, and the origin is seen where it
    // is in the frame.
    out.camera.t = Eigen::Vector3d((out.origin_pixel.x() - 0.5 * W) / P, (out.origin_pixel.y() - 0.5 * H) / P, f / P);
  };
  if (E == 0) {
    // A blob: one short root bone through its centre, as thick as the blob.
    const auto& n = skeleton.nodes[0];
    out.origin_pixel = n.position;
    set_camera();
    const double r = floor_r(n.radius);
    Bone root;
    root.name = "root";
    root.head = Eigen::Vector3d(-0.5 * r, 0, 0);
    root.tail = Eigen::Vector3d(0.5 * r, 0, 0);
    root.radius = r;
    out.skeleton.bones.push_back(root);
    out.bone_edge = {-1};
    Eigen::MatrixX4d profile(2, 4);
    profile << root.head.transpose(), r, root.tail.transpose(), r;
    out.profiles = {profile};
  } else {
    // The trunk: the thickest edge that is not a limb's last segment.
    int root_edge = -1;
    for (int pass = 0; pass < 2 && root_edge < 0; ++pass)
      for (int e = 0; e < E; ++e) {
        const auto& ed = skeleton.edges[e];
        const bool inner = skeleton.nodes[ed.a].degree >= 2 && skeleton.nodes[ed.b].degree >= 2;
        if (pass == 0 && !inner) continue;
        if (root_edge < 0 || ed.mean_radius > skeleton.edges[root_edge].mean_radius) root_edge = e;
      }
    const auto& re = skeleton.edges[root_edge];
    out.origin_pixel = 0.5 * (skeleton.nodes[re.a].position + skeleton.nodes[re.b].position);
    set_camera();

    // Sides: +1 (toward the camera) for branch a of a pair, the nearer one
    // (order_pairs_by_depth), -1 for branch b.
    std::vector<int> side(E, 0), branch_of(E, -1), segment_of(E, 0), pair_of(E, -1);
    for (int b = 0; b < static_cast<int>(out.branches.size()); ++b)
      for (size_t s = 0; s < out.branches[b].edges.size(); ++s) {
        branch_of[out.branches[b].edges[s]] = b;
        segment_of[out.branches[b].edges[s]] = static_cast<int>(s);
      }
    for (int k = 0; k < static_cast<int>(out.pairs.size()); ++k) {
      for (int e : out.branches[out.pairs[k].a].edges) { side[e] = 1; pair_of[e] = k; }
      for (int e : out.branches[out.pairs[k].b].edges) { side[e] = -1; pair_of[e] = k; }
    }
    std::vector<double> radii(E);
    for (int e = 0; e < E; ++e) radii[e] = limb_radius(skeleton, skeleton.edges[e]);
    // Within the body and well in front of the camera whatever the settings.
    const double half_width =
        std::min(options.half_width * floor_r(radii[root_edge]), 0.5 * out.camera.t.z());

    // A pixel lifted onto the plane at depth z: on the camera's ray through it, so that
    // the canonical frame sees every bone and sphere exactly where the skeleton has it.
    const Eigen::Vector3d& t = out.camera.t;
    auto lift_point = [&](const Eigen::Vector2d& p, double z) {
      const double depth = (t.z() - z) / f;  // camera units per pixel at that depth
      return Eigen::Vector3d((p.x() - 0.5 * W) * depth - t.x(), t.y() - (p.y() - 0.5 * H) * depth, z);
    };
    auto lift_radius = [&](double pixels, double z) {
      return std::max(options.min_radius, pixels * (t.z() - z) / f);
    };
    // The spheres along edge e from node `from`, as few as keep the linear interpolation
    // between kept spheres within a tenth of the radius of every sphere in between. A
    // mirrored limb leaves out the stretch inside its junction's disc: that is the trunk,
    // which stays in the plane of symmetry.
    auto profile_of = [&](int e, int from, double z) {
      const Skeleton2DEdge& ed = skeleton.edges[e];
      const int n = static_cast<int>(ed.path.rows());
      std::vector<Eigen::Vector3d> pts;  // (x, y, r) in pixels, from `from` on
      for (int k = 0; k < n; ++k) {
        const int i = from == ed.a ? k : n - 1 - k;
        const Eigen::Vector2d p = ed.path.row(i).transpose();
        const double r = ed.radii[i];
        if (z != 0 && (inside_junction(skeleton.nodes[ed.a], p, r) || inside_junction(skeleton.nodes[ed.b], p, r)))
          continue;
        pts.emplace_back(p.x(), p.y(), r);
      }
      const Eigen::Vector2d pa = skeleton.nodes[from].position;
      if (pts.empty()) {  // all inside the junction: the bone's own line
        const double r = radii[e];
        const Eigen::Vector2d pb = skeleton.nodes[from == ed.a ? ed.b : ed.a].position;
        pts = {Eigen::Vector3d(pa.x(), pa.y(), r), Eigen::Vector3d(pb.x(), pb.y(), r)};
      } else if (z != 0 && skeleton.nodes[from].kind == Skeleton2DNodeKind::kJunction) {
        // Start at the joint, inside the trunk, so that a thin mirrored limb stays joined
        // to the body.
        pts.insert(pts.begin(), Eigen::Vector3d(pa.x(), pa.y(), pts.front().z()));
      }
      std::vector<int> keep{0};
      const int m = static_cast<int>(pts.size());
      while (keep.back() < m - 1) {
        const int i = keep.back();
        int j = i + 1;
        // Extend while every sphere between i and j+1 is well interpolated and the span
        // stays within 4 * profile_step radii.
        while (j + 1 < m) {
          const int c = j + 1;
          const double span = (pts[c].head<2>() - pts[i].head<2>()).norm();
          if (span > options.profile_step * std::max(std::min(pts[i].z(), pts[c].z()), 1.0) * 4) break;
          bool ok = true;
          for (int k = i + 1; k < c && ok; ++k) {
            const double a = (pts[k].head<2>() - pts[i].head<2>()).norm() / std::max(span, 1e-9);
            const Eigen::Vector3d interp = (1 - a) * pts[i] + a * pts[c];
            const double tol = 0.1 * pts[k].z() + 0.5;
            ok = (interp.head<2>() - pts[k].head<2>()).norm() <= tol && std::abs(interp.z() - pts[k].z()) <= tol;
          }
          if (!ok) break;
          j = c;
        }
        keep.push_back(j);
      }
      Eigen::MatrixX4d rows(keep.size(), 4);
      for (size_t k = 0; k < keep.size(); ++k) {
        const Eigen::Vector3d& q = pts[keep[k]];
        rows.row(k).head<3>() = lift_point(q.head<2>(), z).transpose();
        rows(k, 3) = lift_radius(q.z(), z);
      }
      return rows;
    };
    auto make_bone = [&](int e, int from, int to, int parent) {
      Bone b;
      b.parent = parent;
      const double z = side[e] * half_width;
      b.head = lift_point(skeleton.nodes[from].position, z);
      b.tail = lift_point(skeleton.nodes[to].position, z);
      b.radius = lift_radius(radii[e], z);
      if (parent < 0) b.name = "root";
      else if (pair_of[e] >= 0)
        b.name = "pair" + std::to_string(pair_of[e]) + "_" + std::to_string(segment_of[e]) +
                 (side[e] > 0 ? ".L" : ".R");
      else if (branch_of[e] >= 0)
        b.name = "limb" + std::to_string(branch_of[e]) + "_" + std::to_string(segment_of[e]);
      else
        b.name = "body" + std::to_string(e);
      out.skeleton.bones.push_back(b);
      out.bone_edge.push_back(e);
      out.profiles.push_back(profile_of(e, from, z));
      return static_cast<int>(out.skeleton.bones.size()) - 1;
    };
    int a = re.a, b = re.b;
    if (skeleton.nodes[a].position.x() > skeleton.nodes[b].position.x()) std::swap(a, b);
    make_bone(root_edge, a, b, -1);
    // Breadth-first from both ends of the root, so parents come before children.
    const auto inc = skeleton.incidence();
    std::vector<int> used(E, 0);
    used[root_edge] = 1;
    std::vector<std::pair<int, int>> queue{{a, 0}, {b, 0}};
    for (size_t q = 0; q < queue.size(); ++q) {
      const auto [node, parent] = queue[q];
      for (int e : inc[node]) {
        if (used[e]) continue;
        used[e] = 1;
        const int other = skeleton.edges[e].a == node ? skeleton.edges[e].b : skeleton.edges[e].a;
        const int bone = make_bone(e, node, other, parent);
        queue.emplace_back(other, bone);
      }
    }
    // Symmetric bones, segment by segment along the two branches.
    std::vector<int> bone_of_edge(E, -1);
    for (int i = 0; i < static_cast<int>(out.bone_edge.size()); ++i) bone_of_edge[out.bone_edge[i]] = i;
    for (const auto& p : out.pairs) {
      const auto& ea = out.branches[p.a].edges;
      const auto& eb = out.branches[p.b].edges;
      for (size_t s = 0; s < std::min(ea.size(), eb.size()); ++s)
        out.symmetric_bones.push_back({bone_of_edge[ea[s]], bone_of_edge[eb[s]]});
    }
  }

  out.skeleton.Check();
  return out;
}

}  // namespace s3o
