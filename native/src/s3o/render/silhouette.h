// The silhouette of a posed mesh at the working resolution, and its outline vertices.
//
// The rasteriser samples pixel centres (the bundle's convention: pixel (i, j) is covered
// when (i + 0.5, j + 0.5) lies inside or on the edge of a projected triangle), one
// scanline span per row and triangle, so a 4,000-triangle mesh at 480 x 270 renders in a
// fraction of a millisecond. Triangles are clipped against the near plane first, so a
// mesh partly behind the camera renders what is in front of it.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "s3o/render/camera.h"

namespace s3o {

struct SilhouetteOptions {
  double near = kDefaultNear;  // clip plane Z = near, camera units
  void Check() const;          // throws InputError naming the setting
};

// Binary silhouette (CV_8UC1, 0 / 255, camera.height x camera.width) of the mesh V (N x 3,
// camera space), F (M x 3). Zero-area triangles cover nothing; an empty mesh gives an
// empty (all 0) image. Throws InputError for indices out of range or non-finite vertices.
cv::Mat render_silhouette(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                          const PinholeCamera& camera, const SilhouetteOptions& options = {});
// The same into `out` (reallocated only when its size or type differ), for loops.
void render_silhouette(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                       const PinholeCamera& camera, cv::Mat* out,
                       const SilhouetteOptions& options = {});

struct OutlineOptions {
  // A contour vertex is on the outline when its pixel is within this many pixels of the
  // silhouette's boundary (inside distance) or outside the silhouette or the image.
  double band = 1.5;
  double near = kDefaultNear;
  void Check() const;
};

// The outline (silhouette boundary) vertices of a posed mesh, ascending: vertices of
// contour edges (edges between a face turned towards the camera and one turned away, or
// open edges) that project onto the boundary of the rendered silhouette, so that the rim
// of a far limb hidden inside the body's silhouette is left out. `silhouette` is
// render_silhouette(V, F, camera); pass an empty Mat to have it rendered here.
std::vector<int> outline_vertices(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                  const PinholeCamera& camera, const cv::Mat& silhouette = {},
                                  const OutlineOptions& options = {});

}  // namespace s3o
