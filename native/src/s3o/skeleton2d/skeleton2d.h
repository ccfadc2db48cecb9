// The 2D skeleton of a silhouette (paper 3.2, "Canonical Frames and 2D Skeleton
// Extraction"): the mask thinned to a one-pixel medial axis (OpenCV ximgproc), read as a
// graph of endpoints (1 neighbour), junctions (3 or more) and the pixel paths between
// them. Spurs that barely stick out of the body are pruned against the local radius
// (distance transform) and junctions close together are merged, so that a ragged real
// mask gives one tree with one endpoint per limb, head and tail.
//
// Coordinates are continuous pixels of the mask with (0, 0) the top-left corner of the
// image (a pixel's centre is at +0.5), x right and y down, as everywhere in S3O.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace s3o {

struct Skeleton2DOptions {
  // Before thinning the mask is smoothed by a Gaussian of sigma = smooth * body radius
  // (the largest distance to the background) and thresholded at half, which removes the
  // fur and jagged edges that would each grow a whisker. 0 = no smoothing.
  double smooth = 0.05;
  // Subjects thicker than this (body radius in pixels) are thinned at a reduced scale
  // where their radius is this: the skeleton's shape is the same, the cost is far lower
  // and the result does not depend on the working resolution. 0 = full resolution.
  double work_radius = 24;
  // "guohall" or "zhangsuen" (cv::ximgproc::thinning).
  std::string thinning = "guohall";
  // A spur (an endpoint's branch) is pruned while it sticks out of the disc of its
  // junction by less than max(spur_local * junction radius, spur_global * body radius).
  // How far a branch sticks out = how far the union of its maximal discs reaches past
  // the junction's disc, so a limb counts by its length and a bump of the outline by its
  // height.
  double spur_local = 0.5;
  double spur_global = 0.5;
  // Two junctions joined by a path shorter than merge * the larger of their radii become
  // one junction.
  double merge = 1.0;
  // A skeleton left without junctions whose path is shorter than min_path * body radius
  // is a blob: it collapses to a single node with no endpoints (a disc has none).
  double min_path = 1.5;
  // Edges are split at bends (Douglas-Peucker) where the pixel path strays from the
  // straight line by more than bend * the edge's mean radius, so that each edge is close
  // to straight and can become one bone. 0 = never split.
  double bend = 0.75;
  // A mask closer than this many pixels to the image edge touches the border.
  int border_margin = 1;

  void Check() const;  // throws InputError naming the setting at fault
};

enum class Skeleton2DNodeKind { kIsolated, kEndpoint, kBend, kJunction };

struct Skeleton2DNode {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  // continuous pixels
  double radius = 0;  // distance to the background at the node, pixels
  int degree = 0;     // number of edges at the node
  Skeleton2DNodeKind kind = Skeleton2DNodeKind::kIsolated;
};

struct Skeleton2DEdge {
  int a = -1, b = -1;  // node indices
  // The medial-axis pixels from node a to node b, as continuous pixel centres (P x 2),
  // and the distance to the background at each (P).
  Eigen::MatrixX2d path;
  Eigen::VectorXd radii;
  double length = 0;       // polyline length of the path, pixels
  double mean_radius = 0;  // mean of radii, pixels
};

// A tree: edges.size() == nodes.size() - 1, connected. A blob is one node and no edges.
struct Skeleton2D {
  cv::Size image_size;
  std::vector<Skeleton2DNode> nodes;
  std::vector<Skeleton2DEdge> edges;
  double body_radius = 0;      // largest distance to the background in the mask, pixels
  double area = 0;             // foreground pixels of the cleaned mask
  cv::Rect bbox;               // of the cleaned mask, pixels
  bool touches_border = false;  // the mask reaches the image border (a cut-off subject)

  int num_endpoints() const;
  int num_junctions() const;
  // Horizontal over vertical extent of the skeleton's pixels (the paper's rule for the
  // canonical frame: largest in a side view); 0 for a blob. The vertical extent is at
  // least one pixel, so this is finite.
  double extent_ratio() const;
  // Indices of the edges at each node (nodes.size() lists).
  std::vector<std::vector<int>> incidence() const;
};

// The 2D skeleton of `mask` (CV_8UC1, nonzero = foreground). Only the largest
// 8-connected component counts, with its holes filled, so the result is always one tree.
// Throws InputError for a mask that is not single-channel 8-bit or has no foreground.
Skeleton2D skeleton2d(const cv::Mat& mask, const Skeleton2DOptions& options = {});

// Part masks standing in for DINO part clusters: CV_32SC1 of the mask's size, 0 on the
// background and e + 1 on each foreground pixel of `mask` whose nearest skeleton pixel
// lies on edge e (1 everywhere on the foreground of a blob).
cv::Mat part_labels(const cv::Mat& mask, const Skeleton2D& skeleton);

// Debug picture: `frame` (CV_8UC3, or CV_8UC1, or empty for black) of the skeleton's
// image size, with the part labels tinted when given, the edges drawn as their pixel
// paths and the nodes as dots (endpoints green, junctions red, bends yellow), and a line
// of text (endpoint count, extent ratio, `caption`). Returns a CV_8UC3 image.
cv::Mat draw_skeleton2d(const cv::Mat& frame, const Skeleton2D& skeleton,
                        const cv::Mat& labels = cv::Mat(), const std::string& caption = "");

}  // namespace s3o
