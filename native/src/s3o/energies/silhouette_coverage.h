// Silhouette, mask -> mesh (the paper's L_silhouette, second direction; this is what
// grows legs): each boundary pixel of the mask that the rendered silhouette does not cover
// pulls its nearest outline vertex towards it. Point-to-line, as ICP converges best: with
// n the mask's outward normal at the target and t its tangent, d = pi(X) - target,
//   r = weight * (n . d,  tangent_weight * t . d)      (2 residuals, pixels),
// so a vertex is pulled across the mask's edge and only loosely along it (several
// boundary pixels share one vertex; point-to-point would have them fight over it along
// the edge). tangent_weight = 1, or an unknown normal (0), is point-to-point.
// Correspondences are re-found between solves (ICP style) by coverage_correspondences.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "s3o/energies/projection.h"
#include "s3o/render/distance_field.h"

namespace s3o {

struct SilhouetteCoverageTerm {
  static constexpr int kNumPoints = 1;
  static constexpr int kNumResiduals = 2;
  static constexpr bool kUsesFocal = true;

  Eigen::Vector2d target = Eigen::Vector2d::Zero();  // pixel, corner convention
  Eigen::Vector2d normal = Eigen::Vector2d::Zero();  // unit outward normal of the mask; 0: unknown
  FocalProjection projection;
  double weight = 1.0;
  double tangent_weight = 0.1;

  template <typename T>
  bool operator()(const T* focal, const T* const* X, T* residual) const {
    T uv[2];
    if (!projection(focal, X[0], uv)) return false;
    const T dx = uv[0] - T(target.x()), dy = uv[1] - T(target.y());
    if (normal.squaredNorm() < 0.5) {  // no normal: point-to-point
      residual[0] = T(weight) * dx;
      residual[1] = T(weight) * dy;
      return true;
    }
    residual[0] = T(weight) * (T(normal.x()) * dx + T(normal.y()) * dy);
    residual[1] = T(weight * tangent_weight) * (T(-normal.y()) * dx + T(normal.x()) * dy);
    return true;
  }
};

struct CoverageOptions {
  int stride = 2;   // every k-th boundary pixel along the mask's contour
  int offset = 0;   // which of the k (e.g. the frame index)
  // Matches farther than this many pixels are dropped; 0 keeps all (a leg may need to
  // grow far).
  double max_distance = 0;
  // Mask pixels on the frame's border are where the frame cuts the subject, not its
  // outline: they pull nothing.
  bool skip_image_border = true;
  void Check() const;  // throws InputError naming the setting
};

struct CoverageMatch {
  int vertex = -1;                                   // outline vertex pulled
  Eigen::Vector2d target = Eigen::Vector2d::Zero();  // the uncovered boundary pixel's centre
  Eigen::Vector2d normal = Eigen::Vector2d::Zero();  // the mask's outward normal there (unit)
};

// mask, silhouette: CV_8UC1 of one size (nonzero = inside); uv: N x 2 projections of the
// posed vertices (render/project_vertices); outline: the outline vertices. Boundary pixels
// of the mask (its contours, in order) not covered by the silhouette, subsampled, each
// with its nearest outline vertex and the mask's outward normal (central differences of
// the mask's distance field; 0 where they vanish). Empty when nothing is uncovered or there
// is no outline. `field` is DistanceField(mask), which the caller has for the other term.
std::vector<CoverageMatch> coverage_correspondences(const DistanceField& field,
                                                    const cv::Mat& mask, const cv::Mat& silhouette,
                                                    const Eigen::MatrixXd& uv,
                                                    const std::vector<int>& outline,
                                                    const CoverageOptions& options = {});

}  // namespace s3o
