#include "s3o/skeleton2d/skeleton2d.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <set>
#include <utility>

#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc.hpp>

#include "s3o/core/error.h"

namespace s3o {

void Skeleton2DOptions::Check() const {
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  require(in(smooth, 0, 1), "skeleton2d.smooth must be between 0 and 1 (a fraction of the body radius)");
  require(work_radius == 0 || in(work_radius, 4, 10000),
          "skeleton2d.work_radius must be 0 (full resolution) or between 4 and 10000 pixels");
  require(thinning == "guohall" || thinning == "zhangsuen",
          "skeleton2d.thinning must be \"guohall\" or \"zhangsuen\", not \"" + thinning + "\"");
  require(in(spur_local, 0, 20), "skeleton2d.spur_local must be between 0 and 20");
  require(in(spur_global, 0, 20), "skeleton2d.spur_global must be between 0 and 20");
  require(in(merge, 0, 20), "skeleton2d.merge must be between 0 and 20");
  require(in(min_path, 0, 100), "skeleton2d.min_path must be between 0 and 100");
  require(in(bend, 0, 100), "skeleton2d.bend must be between 0 and 100 (0 = never split)");
  require(border_margin >= 0 && border_margin <= 1000,
          "skeleton2d.border_margin must be between 0 and 1000 pixels");
}

int Skeleton2D::num_endpoints() const {
  return static_cast<int>(std::count_if(nodes.begin(), nodes.end(), [](const Skeleton2DNode& n) {
    return n.kind == Skeleton2DNodeKind::kEndpoint;
  }));
}

int Skeleton2D::num_junctions() const {
  return static_cast<int>(std::count_if(nodes.begin(), nodes.end(), [](const Skeleton2DNode& n) {
    return n.kind == Skeleton2DNodeKind::kJunction;
  }));
}

double Skeleton2D::extent_ratio() const {
  if (edges.empty()) return 0;
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  auto add = [&](const Eigen::Vector2d& p) {
    x0 = std::min(x0, p.x()); x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y()); y1 = std::max(y1, p.y());
  };
  for (const auto& n : nodes) add(n.position);
  for (const auto& e : edges)
    for (int i = 0; i < e.path.rows(); ++i) add(e.path.row(i).transpose());
  return (x1 - x0) / std::max(y1 - y0, 1.0);
}

std::vector<std::vector<int>> Skeleton2D::incidence() const {
  std::vector<std::vector<int>> inc(nodes.size());
  for (int e = 0; e < static_cast<int>(edges.size()); ++e) {
    inc[edges[e].a].push_back(e);
    if (edges[e].b != edges[e].a) inc[edges[e].b].push_back(e);
  }
  return inc;
}

namespace {

// The largest 8-connected component of `bin` (0/255) with its holes filled, 0/255.
cv::Mat largest_component_filled(const cv::Mat& bin) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
  if (n <= 1) return cv::Mat::zeros(bin.size(), CV_8UC1);
  int best = 1;
  for (int i = 2; i < n; ++i)
    if (stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA)) best = i;
  cv::Mat comp = (labels == best);
  // Holes: background not 4-connected to the outside (the dual of 8-connected foreground).
  cv::Mat padded;
  cv::copyMakeBorder(comp, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::floodFill(padded, cv::Point(0, 0), cv::Scalar(128), nullptr, cv::Scalar(0), cv::Scalar(0), 4);
  cv::Mat filled = (padded != 128);
  return filled(cv::Rect(1, 1, bin.cols, bin.rows)).clone();
}

struct GNode {
  Eigen::Vector2d pos;  // padded-image continuous pixels
  double r = 0;
  bool alive = true;
};

struct GEdge {
  int a = -1, b = -1;
  std::vector<cv::Point> px;  // padded-image pixels from node a to node b
  bool alive = true;
};

Eigen::Vector2d centre(const cv::Point& p) { return Eigen::Vector2d(p.x + 0.5, p.y + 0.5); }

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  }
  bool unite(int a, int b) {
    a = find(a); b = find(b);
    if (a == b) return false;
    parent[std::max(a, b)] = std::min(a, b);
    return true;
  }
};

// The skeleton graph while it is pruned: nodes and edges are only ever marked dead, so
// indices stay valid.
class Graph {
 public:
  Graph(const cv::Mat& skel, const cv::Mat& dt) : skel_(skel), dt_(dt) { build(); }

  std::vector<GNode> nodes;
  std::vector<GEdge> edges;

  double radius_at(const cv::Point& p) const { return dt_.at<float>(p.y, p.x); }

  double length(const GEdge& e) const {
    double len = 0;
    Eigen::Vector2d prev = nodes[e.a].pos;
    for (const auto& p : e.px) {
      len += (centre(p) - prev).norm();
      prev = centre(p);
    }
    return len + (nodes[e.b].pos - prev).norm();
  }

  std::vector<int> degrees() const {
    std::vector<int> deg(nodes.size(), 0);
    for (const auto& e : edges)
      if (e.alive) { ++deg[e.a]; ++deg[e.b]; }
    return deg;
  }

  std::vector<std::vector<int>> incidence() const {
    std::vector<std::vector<int>> inc(nodes.size());
    for (int i = 0; i < static_cast<int>(edges.size()); ++i)
      if (edges[i].alive) { inc[edges[i].a].push_back(i); inc[edges[i].b].push_back(i); }
    return inc;
  }

  // Keeps a spanning tree of the largest component (by path length): thinning a region
  // without holes gives a tree, but a few pixel-level cycles can remain.
  void make_tree() {
    for (auto& e : edges)
      if (e.a == e.b) e.alive = false;
    std::vector<int> order;
    for (int i = 0; i < static_cast<int>(edges.size()); ++i)
      if (edges[i].alive) order.push_back(i);
    std::vector<double> mean_r(edges.size(), 0);
    for (int i : order) {
      double s = 0;
      for (const auto& p : edges[i].px) s += radius_at(p);
      mean_r[i] = edges[i].px.empty() ? 0 : s / edges[i].px.size();
    }
    // Thickest first, so that a cycle loses its thinnest link (where two parts touch).
    std::stable_sort(order.begin(), order.end(),
                     [&](int x, int y) { return mean_r[x] > mean_r[y]; });
    UnionFind uf(static_cast<int>(nodes.size()));
    for (int i : order)
      if (!uf.unite(edges[i].a, edges[i].b)) edges[i].alive = false;
    // Largest component by total length; a lone node counts by its radius.
    std::vector<double> size(nodes.size(), 0);
    for (int i = 0; i < static_cast<int>(nodes.size()); ++i) size[uf.find(i)] += 1e-6 * nodes[i].r;
    for (const auto& e : edges)
      if (e.alive) size[uf.find(e.a)] += length(e);
    int best = -1;
    for (int i = 0; i < static_cast<int>(nodes.size()); ++i)
      if (uf.find(i) == i && (best < 0 || size[i] > size[best])) best = i;
    for (int i = 0; i < static_cast<int>(nodes.size()); ++i)
      if (uf.find(i) != best) nodes[i].alive = false;
    for (auto& e : edges)
      if (!nodes[e.a].alive) e.alive = false;
  }

  // Joins the two edges at every node of degree 2 into one.
  void collapse_degree2() {
    bool changed = true;
    while (changed) {
      changed = false;
      auto inc = incidence();
      for (int n = 0; n < static_cast<int>(nodes.size()); ++n) {
        if (!nodes[n].alive || inc[n].size() != 2) continue;
        const int i = inc[n][0], j = inc[n][1];
        if (i == j || !edges[i].alive || !edges[j].alive) continue;
        GEdge e1 = edges[i], e2 = edges[j];
        if (e1.b != n) reverse(e1);
        if (e2.a != n) reverse(e2);
        if (e1.a == e2.b) continue;  // would close a loop; cannot happen in a tree
        GEdge joined;
        joined.a = e1.a;
        joined.b = e2.b;
        joined.px = e1.px;
        for (const auto& p : e2.px)
          if (joined.px.empty() || joined.px.back() != p) joined.px.push_back(p);
        edges[i].alive = edges[j].alive = false;
        nodes[n].alive = false;
        edges.push_back(std::move(joined));
        changed = true;
        break;  // the incidence lists are stale now
      }
    }
  }

  static void reverse(GEdge& e) {
    std::swap(e.a, e.b);
    std::reverse(e.px.begin(), e.px.end());
  }

  // How far the union of the discs along leaf edge e reaches past the disc of junction j.
  double protrusion(const GEdge& e, int j) const {
    const GNode& jn = nodes[j];
    double reach = jn.r;
    for (const auto& p : e.px) reach = std::max(reach, (centre(p) - jn.pos).norm() + radius_at(p));
    return reach - jn.r;
  }

  // Contracts edge i into its end a; the new node sits at the thickest point of the edge.
  void contract(int i) {
    GEdge& e = edges[i];
    const int a = e.a, b = e.b;
    Eigen::Vector2d pos = nodes[a].r >= nodes[b].r ? nodes[a].pos : nodes[b].pos;
    double r = std::max(nodes[a].r, nodes[b].r);
    for (const auto& p : e.px)
      if (radius_at(p) > r) { r = radius_at(p); pos = centre(p); }
    e.alive = false;
    nodes[a].pos = pos;
    nodes[a].r = r;
    nodes[b].alive = false;
    for (auto& f : edges) {
      if (!f.alive) continue;
      if (f.a == b) f.a = a;
      if (f.b == b) f.b = a;
      if (f.a == f.b) f.alive = false;
    }
  }

 private:
  const cv::Mat& skel_;  // CV_8UC1 0/1, padded: no skeleton pixel on the image edge
  const cv::Mat& dt_;    // CV_32FC1

  bool on(int x, int y) const { return skel_.at<uchar>(y, x) != 0; }

  // Neighbours by m-adjacency: 4-neighbours, and diagonal ones only where no 4-neighbour
  // already connects the two, so that a staircase is a path and not a row of junctions.
  int neighbours(const cv::Point& p, cv::Point out[8]) const {
    int n = 0;
    static const int d4[4][2] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
    for (const auto& d : d4)
      if (on(p.x + d[0], p.y + d[1])) out[n++] = cv::Point(p.x + d[0], p.y + d[1]);
    static const int dd[4][2] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
    for (const auto& d : dd)
      if (on(p.x + d[0], p.y + d[1]) && !on(p.x + d[0], p.y) && !on(p.x, p.y + d[1]))
        out[n++] = cv::Point(p.x + d[0], p.y + d[1]);
    return n;
  }

  void build() {
    const int W = skel_.cols, H = skel_.rows;
    std::vector<cv::Point> pixels;
    for (int y = 1; y < H - 1; ++y)
      for (int x = 1; x < W - 1; ++x)
        if (on(x, y)) pixels.emplace_back(x, y);
    cv::Mat1i degree(H, W, 0), node_of(H, W, -1);
    cv::Point nb[8];
    for (const auto& p : pixels) degree(p) = neighbours(p, nb);

    // Nodes: endpoints and isolated pixels alone, junction pixels by 8-connected cluster.
    for (const auto& p : pixels) {
      if (node_of(p) >= 0 || degree(p) == 2) continue;
      const int id = static_cast<int>(nodes.size());
      std::vector<cv::Point> cluster{p};
      node_of(p) = id;
      if (degree(p) >= 3) {
        for (size_t k = 0; k < cluster.size(); ++k)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const cv::Point q(cluster[k].x + dx, cluster[k].y + dy);
              if (on(q.x, q.y) && node_of(q) < 0 && degree(q) >= 3) {
                node_of(q) = id;
                cluster.push_back(q);
              }
            }
      }
      GNode node;
      node.pos.setZero();
      for (const auto& q : cluster) {
        node.pos += centre(q);
        node.r = std::max(node.r, radius_at(q));
      }
      node.pos /= static_cast<double>(cluster.size());
      nodes.push_back(node);
    }

    cv::Mat1b visited(H, W, uchar(0));
    std::set<std::pair<int, int>> direct;
    auto trace_from = [&](const cv::Point& p) {
      cv::Point nbp[8];
      const int k = neighbours(p, nbp);
      for (int i = 0; i < k; ++i) {
        const cv::Point q = nbp[i];
        if (node_of(q) == node_of(p)) continue;
        if (node_of(q) >= 0) {
          const auto key = std::minmax(node_of(p), node_of(q));
          if (direct.insert(key).second) {
            GEdge e;
            e.a = node_of(p); e.b = node_of(q); e.px = {p, q};
            edges.push_back(e);
          }
          continue;
        }
        if (visited(q)) continue;
        GEdge e;
        e.a = node_of(p);
        e.px = {p, q};
        visited(q) = 1;
        cv::Point prev = p, cur = q;
        for (;;) {
          cv::Point nc[8];
          const int m = neighbours(cur, nc);
          cv::Point next(-1, -1);
          for (int t = 0; t < m; ++t)
            if (nc[t] != prev) { next = nc[t]; break; }
          if (next.x < 0) { next = prev; }  // cannot happen for degree 2; stay safe
          e.px.push_back(next);
          if (node_of(next) >= 0) { e.b = node_of(next); break; }
          if (visited(next)) { e.b = -1; break; }
          visited(next) = 1;
          prev = cur;
          cur = next;
        }
        if (e.b >= 0) edges.push_back(std::move(e));
      }
    };
    for (const auto& p : pixels)
      if (node_of(p) >= 0) trace_from(p);
    // Pure cycles (no node on them) get a node so that they are seen; they become
    // self-loops that make_tree drops.
    for (const auto& p : pixels) {
      if (node_of(p) >= 0 || visited(p)) continue;
      GNode node;
      node.pos = centre(p);
      node.r = radius_at(p);
      node_of(p) = static_cast<int>(nodes.size());
      nodes.push_back(node);
      visited(p) = 1;
      trace_from(p);
    }
  }
};

// Douglas-Peucker on points[lo..hi]: appends to `keep` the indices strictly inside that
// stray more than eps from the chords.
void douglas_peucker(const std::vector<Eigen::Vector2d>& pts, int lo, int hi, double eps,
                     std::vector<int>& keep) {
  if (hi - lo < 2) return;
  const Eigen::Vector2d a = pts[lo], b = pts[hi];
  const Eigen::Vector2d d = b - a;
  const double len = d.norm();
  double worst = -1;
  int at = -1;
  for (int i = lo + 1; i < hi; ++i) {
    const Eigen::Vector2d v = pts[i] - a;
    const double dist = len > 1e-9 ? std::abs(d.x() * v.y() - d.y() * v.x()) / len : v.norm();
    if (dist > worst) { worst = dist; at = i; }
  }
  if (worst <= eps) return;
  douglas_peucker(pts, lo, at, eps, keep);
  keep.push_back(at);
  douglas_peucker(pts, at, hi, eps, keep);
}

}  // namespace

Skeleton2D skeleton2d(const cv::Mat& mask, const Skeleton2DOptions& options) {
  options.Check();
  if (mask.empty() || mask.type() != CV_8UC1)
    throw InputError("a mask must be a single-channel 8-bit image");
  Skeleton2D out;
  out.image_size = mask.size();
  const cv::Mat clean = largest_component_filled(mask > 0);
  out.area = cv::countNonZero(clean);
  if (out.area == 0) throw InputError("the mask is empty: there is no foreground to make a skeleton of");
  out.bbox = cv::boundingRect(clean);
  const int m = options.border_margin;
  out.touches_border = out.bbox.x < m || out.bbox.y < m || out.bbox.br().x > mask.cols - m ||
                       out.bbox.br().y > mask.rows - m;

  // Work in a crop around the subject (thinning costs per pixel and pass), with a margin
  // for the smoothing; the crop's own one-pixel zero border makes the image edge count as
  // background for thinning and distances.
  {
    cv::Mat dt_full;
    cv::Mat padded_full;
    cv::copyMakeBorder(clean(out.bbox), padded_full, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::distanceTransform(padded_full, dt_full, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    double max_dt = 0;
    cv::minMaxLoc(dt_full, nullptr, &max_dt);
    out.body_radius = max_dt;
  }
  const double sigma = options.smooth * out.body_radius;
  const int margin = sigma >= 0.5 ? static_cast<int>(std::ceil(3 * sigma)) + 2 : 0;
  const cv::Rect roi = cv::Rect(out.bbox.x - margin, out.bbox.y - margin, out.bbox.width + 2 * margin,
                                out.bbox.height + 2 * margin) &
                       cv::Rect(0, 0, mask.cols, mask.rows);
  auto pad = [](const cv::Mat& img) {
    cv::Mat p;
    cv::copyMakeBorder(img, p, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    return p;
  };
  cv::Mat shape = pad(clean(roi));
  if (sigma >= 0.5) {
    cv::Mat f;
    clean(roi).convertTo(f, CV_32F, 1.0 / 255.0);
    // Replicated border: where the crop meets the frame's edge, a subject cut off by the
    // frame stays cut off rather than rounded; elsewhere the margin is background.
    cv::GaussianBlur(f, f, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
    const cv::Mat smoothed = largest_component_filled(f >= 0.5f);
    // Smoothing must not eat the subject (a sliver thinner than sigma would vanish).
    if (cv::countNonZero(smoothed) >= 0.5 * out.area) shape = pad(smoothed);
  }
  // Thinning costs grow with the cube of the body's radius in pixels and the skeleton's
  // shape does not need more, so large subjects are thinned at a reduced scale.
  double sx = 1, sy = 1;
  if (options.work_radius > 0 && out.body_radius > options.work_radius) {
    const double f = options.work_radius / out.body_radius;
    const cv::Mat inner = shape(cv::Rect(1, 1, shape.cols - 2, shape.rows - 2));
    cv::Mat small;
    cv::resize(inner, small, cv::Size(), f, f, cv::INTER_AREA);
    small = largest_component_filled(small >= 128);
    if (cv::countNonZero(small) > 0) {
      sx = static_cast<double>(small.cols) / inner.cols;
      sy = static_cast<double>(small.rows) / inner.rows;
      shape = pad(small);
    }
  }
  const double s_radius = 0.5 * (sx + sy);
  cv::Mat dt;
  cv::distanceTransform(shape, dt, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);

  cv::Mat thin;
  cv::ximgproc::thinning(shape, thin,
                         options.thinning == "zhangsuen" ? cv::ximgproc::THINNING_ZHANGSUEN
                                                         : cv::ximgproc::THINNING_GUOHALL);
  cv::Mat skel = (thin > 0) / 255;
  // The border row/column of the padded image is never foreground, so neighbour lookups
  // stay inside.
  if (cv::countNonZero(skel) == 0) {
    // A shape too thin to thin (one pixel): its own pixels are the skeleton.
    skel = (shape > 0) / 255;
  }

  Graph g(skel, dt);
  g.make_tree();
  const double R = std::max(out.body_radius * s_radius, 1.0);  // in the thinning's pixels
  for (;;) {
    g.collapse_degree2();
    const auto deg = g.degrees();
    // Spurs: edges from an endpoint to a junction; the least significant goes first
    // (as in discrete skeleton evolution), since pruning it changes its neighbours.
    int worst = -1;
    double worst_sig = 1.0;
    for (int i = 0; i < static_cast<int>(g.edges.size()); ++i) {
      const GEdge& e = g.edges[i];
      if (!e.alive) continue;
      int j = -1;
      if (deg[e.a] == 1 && deg[e.b] >= 3) j = e.b;
      if (deg[e.b] == 1 && deg[e.a] >= 3) j = e.a;
      if (j < 0) continue;
      const double threshold =
          std::max({options.spur_local * g.nodes[j].r, options.spur_global * R, 1e-9});
      const double sig = g.protrusion(e, j) / threshold;
      if (sig < worst_sig) { worst_sig = sig; worst = i; }
    }
    if (worst >= 0) {
      GEdge& e = g.edges[worst];
      e.alive = false;
      g.nodes[deg[e.a] == 1 ? e.a : e.b].alive = false;
      continue;
    }
    // Junctions close together: contract the shortest such link.
    int shortest = -1;
    double shortest_len = 1e300;
    for (int i = 0; i < static_cast<int>(g.edges.size()); ++i) {
      const GEdge& e = g.edges[i];
      if (!e.alive || deg[e.a] < 3 || deg[e.b] < 3) continue;
      const double len = g.length(e);
      if (len < options.merge * std::max(g.nodes[e.a].r, g.nodes[e.b].r) && len < shortest_len) {
        shortest_len = len;
        shortest = i;
      }
    }
    if (shortest >= 0) {
      g.contract(shortest);
      continue;
    }
    break;
  }

  // Without junctions: a path, or a blob if the path is short for the body.
  {
    const auto deg = g.degrees();
    bool any_junction = false;
    int alive_edges = 0;
    for (size_t n = 0; n < g.nodes.size(); ++n)
      if (g.nodes[n].alive && deg[n] >= 3) any_junction = true;
    for (const auto& e : g.edges) alive_edges += e.alive ? 1 : 0;
    if (!any_junction && alive_edges <= 1) {
      int path = -1;
      for (int i = 0; i < static_cast<int>(g.edges.size()); ++i)
        if (g.edges[i].alive) path = i;
      if (path < 0 || g.length(g.edges[path]) < options.min_path * R) {
        // Keep one node at the thickest point.
        GNode blob;
        blob.r = -1;
        for (const auto& n : g.nodes)
          if (n.alive && n.r > blob.r) blob = n;
        if (path >= 0)
          for (const auto& p : g.edges[path].px)
            if (g.radius_at(p) > blob.r) { blob.r = g.radius_at(p); blob.pos = centre(p); }
        if (blob.r < 0) {  // no skeleton at all: the centre of the largest disc
          cv::Point at;
          double r = 0;
          cv::minMaxLoc(dt, nullptr, &r, nullptr, &at);
          blob.pos = centre(at);
          blob.r = r;
        }
        blob.alive = true;
        for (auto& n : g.nodes) n.alive = false;
        for (auto& e : g.edges) e.alive = false;
        g.nodes.push_back(blob);
      }
    }
  }

  // Output: nodes renumbered in order, edges split at bends.
  // From the padded (and maybe reduced) crop back to image pixels.
  auto to_image = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector2d(roi.x + (p.x() - 1.0) / sx, roi.y + (p.y() - 1.0) / sy);
  };
  std::vector<int> index(g.nodes.size(), -1);
  for (size_t n = 0; n < g.nodes.size(); ++n) {
    if (!g.nodes[n].alive) continue;
    index[n] = static_cast<int>(out.nodes.size());
    Skeleton2DNode node;
    node.position = to_image(g.nodes[n].pos);
    node.radius = g.nodes[n].r / s_radius;
    out.nodes.push_back(node);
  }
  for (const auto& e : g.edges) {
    if (!e.alive || index[e.a] < 0 || index[e.b] < 0) continue;
    std::vector<Eigen::Vector2d> pts;
    std::vector<double> rad;
    for (const auto& p : e.px) {
      pts.push_back(to_image(centre(p)));
      rad.push_back(g.radius_at(p) / s_radius);
    }
    const double mean_r =
        rad.empty() ? 0 : std::accumulate(rad.begin(), rad.end(), 0.0) / rad.size();
    std::vector<int> cuts;
    if (options.bend > 0 && pts.size() >= 3) {
      // The chord runs between the nodes, which may sit off the path after a merge.
      std::vector<Eigen::Vector2d> poly = pts;
      poly.front() = out.nodes[index[e.a]].position;
      poly.back() = out.nodes[index[e.b]].position;
      douglas_peucker(poly, 0, static_cast<int>(poly.size()) - 1,
                      options.bend * std::max(mean_r, 1.0), cuts);
    }
    std::vector<int> ends{index[e.a]};
    for (int c : cuts) {
      Skeleton2DNode node;
      node.position = pts[c];
      node.radius = rad[c];
      ends.push_back(static_cast<int>(out.nodes.size()));
      out.nodes.push_back(node);
    }
    ends.push_back(index[e.b]);
    std::vector<int> bounds{0};
    for (int c : cuts) bounds.push_back(c);
    bounds.push_back(static_cast<int>(pts.size()) - 1);
    for (size_t s = 0; s + 1 < ends.size(); ++s) {
      Skeleton2DEdge edge;
      edge.a = ends[s];
      edge.b = ends[s + 1];
      const int lo = bounds[s], hi = bounds[s + 1];
      const int count = hi - lo + 1;
      edge.path.resize(count, 2);
      edge.radii.resize(count);
      for (int i = 0; i < count; ++i) {
        edge.path.row(i) = pts[lo + i].transpose();
        edge.radii[i] = rad[lo + i];
      }
      edge.mean_radius = edge.radii.mean();
      Eigen::Vector2d prev = out.nodes[edge.a].position;
      for (int i = 0; i < count; ++i) {
        edge.length += (edge.path.row(i).transpose() - prev).norm();
        prev = edge.path.row(i).transpose();
      }
      edge.length += (out.nodes[edge.b].position - prev).norm();
      out.edges.push_back(std::move(edge));
    }
  }
  for (const auto& e : out.edges) {
    ++out.nodes[e.a].degree;
    ++out.nodes[e.b].degree;
  }
  for (auto& n : out.nodes)
    n.kind = n.degree == 0   ? Skeleton2DNodeKind::kIsolated
             : n.degree == 1 ? Skeleton2DNodeKind::kEndpoint
             : n.degree == 2 ? Skeleton2DNodeKind::kBend
                             : Skeleton2DNodeKind::kJunction;
  return out;
}

cv::Mat part_labels(const cv::Mat& mask, const Skeleton2D& skeleton) {
  if (mask.empty() || mask.type() != CV_8UC1)
    throw InputError("a mask must be a single-channel 8-bit image");
  if (mask.size() != skeleton.image_size)
    throw InputError("the mask and its skeleton have different image sizes");
  cv::Mat out = cv::Mat::zeros(mask.size(), CV_32SC1);
  if (skeleton.edges.empty()) {
    out.setTo(1, mask > 0);
    return out;
  }
  cv::Mat src(mask.size(), CV_8UC1, cv::Scalar(255));
  std::vector<std::pair<cv::Point, int>> owners;
  for (int e = 0; e < static_cast<int>(skeleton.edges.size()); ++e) {
    const auto& path = skeleton.edges[e].path;
    for (int i = 0; i < path.rows(); ++i) {
      const cv::Point p(static_cast<int>(std::floor(path(i, 0))), static_cast<int>(std::floor(path(i, 1))));
      if (p.x < 0 || p.y < 0 || p.x >= mask.cols || p.y >= mask.rows) continue;
      src.at<uchar>(p) = 0;
      owners.emplace_back(p, e);
    }
  }
  if (owners.empty()) {
    out.setTo(1, mask > 0);
    return out;
  }
  cv::Mat dist, labels;
  cv::distanceTransform(src, dist, labels, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_PIXEL);
  double max_label = 0;
  cv::minMaxLoc(labels, nullptr, &max_label);
  std::vector<int> lut(static_cast<size_t>(max_label) + 1, 0);
  // Later edges win on shared pixels; the middle of an edge's path is never shared.
  for (const auto& [p, e] : owners) lut[labels.at<int>(p)] = e + 1;
  for (int y = 0; y < mask.rows; ++y) {
    const uchar* m = mask.ptr<uchar>(y);
    const int* l = labels.ptr<int>(y);
    int* o = out.ptr<int>(y);
    for (int x = 0; x < mask.cols; ++x)
      if (m[x]) o[x] = lut[l[x]];
  }
  return out;
}

cv::Mat draw_skeleton2d(const cv::Mat& frame, const Skeleton2D& skeleton, const cv::Mat& labels,
                        const std::string& caption) {
  cv::Mat img;
  if (frame.empty()) img = cv::Mat::zeros(skeleton.image_size, CV_8UC3);
  else if (frame.type() == CV_8UC1) cv::cvtColor(frame, img, cv::COLOR_GRAY2BGR);
  else if (frame.type() == CV_8UC3) img = frame.clone();
  else throw InputError("a frame to draw on must be an 8-bit image with 1 or 3 channels");
  if (img.size() != skeleton.image_size) cv::resize(img, img, skeleton.image_size);
  if (!labels.empty() && labels.type() == CV_32SC1 && labels.size() == img.size()) {
    // A fixed palette of well-separated hues, so pictures are the same run to run.
    std::map<int, cv::Vec3b> palette;
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x) {
        const int l = labels.at<int>(y, x);
        if (l <= 0) continue;
        auto it = palette.find(l);
        if (it == palette.end()) {
          const double hue = std::fmod(l * 0.618033988749895, 1.0) * 180.0;
          cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue, 200, 255)), bgr;
          cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
          it = palette.emplace(l, bgr.at<cv::Vec3b>(0, 0)).first;
        }
        const cv::Vec3b c = it->second;
        cv::Vec3b& p = img.at<cv::Vec3b>(y, x);
        for (int k = 0; k < 3; ++k) p[k] = static_cast<uchar>(0.5 * p[k] + 0.5 * c[k]);
      }
  }
  const int thick = std::max(1, static_cast<int>(std::round(img.rows / 300.0)));
  auto pt = [](const Eigen::Vector2d& p) {
    return cv::Point(static_cast<int>(std::floor(p.x())), static_cast<int>(std::floor(p.y())));
  };
  for (const auto& e : skeleton.edges) {
    std::vector<cv::Point> poly{pt(skeleton.nodes[e.a].position)};
    for (int i = 0; i < e.path.rows(); ++i) poly.push_back(pt(e.path.row(i).transpose()));
    poly.push_back(pt(skeleton.nodes[e.b].position));
    cv::polylines(img, poly, false, cv::Scalar(255, 128, 0), thick, cv::LINE_AA);
  }
  for (const auto& n : skeleton.nodes) {
    cv::Scalar colour = n.kind == Skeleton2DNodeKind::kEndpoint   ? cv::Scalar(0, 220, 0)
                        : n.kind == Skeleton2DNodeKind::kJunction ? cv::Scalar(0, 0, 255)
                        : n.kind == Skeleton2DNodeKind::kBend     ? cv::Scalar(0, 220, 220)
                                                                  : cv::Scalar(255, 0, 255);
    cv::circle(img, pt(n.position), 2 * thick + 1, colour, cv::FILLED, cv::LINE_AA);
  }
  char text[256];
  std::snprintf(text, sizeof(text), "endpoints %d  junctions %d  ratio %.2f%s %s",
                skeleton.num_endpoints(), skeleton.num_junctions(), skeleton.extent_ratio(),
                skeleton.touches_border ? "  (border)" : "", caption.c_str());
  const double font = std::max(0.4, img.rows / 700.0);
  cv::putText(img, text, cv::Point(6, static_cast<int>(20 * font / 0.5)), cv::FONT_HERSHEY_SIMPLEX,
              font, cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA);
  cv::putText(img, text, cv::Point(6, static_cast<int>(20 * font / 0.5)), cv::FONT_HERSHEY_SIMPLEX,
              font, cv::Scalar(255, 255, 255), thick, cv::LINE_AA);
  return img;
}

}  // namespace s3o
