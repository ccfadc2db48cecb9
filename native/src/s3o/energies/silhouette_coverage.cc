#include "s3o/energies/silhouette_coverage.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/energies/nearest.h"
#include "s3o/energies/subsample.h"

namespace s3o {

void CoverageOptions::Check() const {
  check_stride(stride, "silhouette coverage stride");
  require(max_distance >= 0 && std::isfinite(max_distance),
          "silhouette coverage max_distance must be non-negative");
}

std::vector<CoverageMatch> coverage_correspondences(const DistanceField& field,
                                                    const cv::Mat& mask, const cv::Mat& silhouette,
                                                    const Eigen::MatrixXd& uv,
                                                    const std::vector<int>& outline,
                                                    const CoverageOptions& options) {
  options.Check();
  if (mask.empty() || mask.type() != CV_8UC1 || silhouette.size() != mask.size() ||
      silhouette.type() != CV_8UC1)
    throw InputError("the mask and the rendered silhouette must be CV_8UC1 images of one size");
  if (field.width() != mask.cols || field.height() != mask.rows)
    throw InputError("the distance field must be the mask's");
  if (uv.rows() > 0 && uv.cols() != 2) throw InputError("projections must be an N x 2 matrix");
  std::vector<CoverageMatch> out;
  if (outline.empty()) return out;

  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask != 0, contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  std::vector<Eigen::Vector2d> targets, normals;
  const cv::Mat& D = field.values();
  auto at = [&](int x, int y) {
    return static_cast<double>(D.at<float>(std::clamp(y, 0, D.rows - 1), std::clamp(x, 0, D.cols - 1)));
  };
  int index = 0;
  for (const auto& contour : contours)
    for (const cv::Point& p : contour) {
      if (!keep_kth(index++, options.stride, options.offset)) continue;
      if (options.skip_image_border &&
          (p.x == 0 || p.y == 0 || p.x == mask.cols - 1 || p.y == mask.rows - 1))
        continue;
      if (silhouette.at<uint8_t>(p.y, p.x) != 0) continue;
      targets.emplace_back(p.x + 0.5, p.y + 0.5);
      Eigen::Vector2d g(at(p.x + 1, p.y) - at(p.x - 1, p.y), at(p.x, p.y + 1) - at(p.x, p.y - 1));
      const double norm = g.norm();
      normals.push_back(norm > 1e-9 ? Eigen::Vector2d(g / norm) : Eigen::Vector2d::Zero());
    }
  if (targets.empty()) return out;

  Eigen::MatrixXd points(outline.size(), 2);
  for (size_t k = 0; k < outline.size(); ++k) {
    if (outline[k] < 0 || outline[k] >= uv.rows())
      throw InputError("an outline vertex index is out of range");
    points.row(k) = uv.row(outline[k]);
  }
  Eigen::MatrixXd queries(targets.size(), 2);
  for (size_t k = 0; k < targets.size(); ++k) queries.row(k) = targets[k].transpose();
  std::vector<double> d2;
  const std::vector<int> nearest = nearest_neighbors(points, queries, &d2);
  const double max2 = options.max_distance * options.max_distance;
  for (size_t k = 0; k < targets.size(); ++k) {
    if (options.max_distance > 0 && d2[k] > max2) continue;
    out.push_back({outline[nearest[k]], targets[k], normals[k]});
  }
  return out;
}

}  // namespace s3o
