#include "s3o/fine/pose_retrieval.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <tuple>

#include <opencv2/imgproc.hpp>

#include "s3o/fine/energy_solve.h"

namespace s3o {

SilhouetteShape silhouette_shape(const cv::Mat& mask) {
  SilhouetteShape s;
  if (mask.empty()) return s;
  const cv::Moments m = cv::moments(mask, true);
  if (m.m00 < 1) return s;
  s.area = m.m00;
  s.centroid = Eigen::Vector2d(m.m10 / m.m00, m.m01 / m.m00);
  const double half = kShapeSize / 2.0;
  const double k = half / (kShapeWindow * std::sqrt(m.m00));
  const cv::Mat A = (cv::Mat_<double>(2, 3) << k, 0, half - k * s.centroid.x(), 0, k, half - k * s.centroid.y());
  cv::Mat binary = mask > 0, warped;
  cv::warpAffine(binary, warped, A, cv::Size(kShapeSize, kShapeSize), cv::INTER_AREA);
  s.picture = warped > 127;
  return s;
}

double shape_similarity(const SilhouetteShape& a, const SilhouetteShape& b) {
  // silhouette_iou calls two empty pictures alike; a shape without pixels matches nothing.
  if (cv::countNonZero(a.picture) == 0 || cv::countNonZero(b.picture) == 0) return 0;
  return silhouette_iou(a.picture, b.picture);
}

std::vector<int> similar_frames(const std::vector<SilhouetteShape>& shapes, const std::vector<uint8_t>& known,
                                int t, int count, int exclude_within) {
  const int T = static_cast<int>(shapes.size());
  std::vector<int> out;
  if (t < 0 || t >= T || shapes[t].picture.empty() || count <= 0) return out;
  std::vector<std::tuple<double, int, int>> ranked;  // (-similarity, distance, frame)
  for (int s = 0; s < T && s < static_cast<int>(known.size()); ++s) {
    if (!known[s] || std::abs(s - t) <= exclude_within || shapes[s].picture.empty()) continue;
    ranked.emplace_back(-shape_similarity(shapes[t], shapes[s]), std::abs(s - t), s);
  }
  std::sort(ranked.begin(), ranked.end());
  for (int k = 0; k < std::min<int>(count, ranked.size()); ++k) out.push_back(std::get<2>(ranked[k]));
  return out;
}

FramePose pose_at_silhouette(const FramePose& pose, const PinholeCamera& camera, const SilhouetteShape& from,
                             const SilhouetteShape& to) {
  const Eigen::Vector3d& t = pose.translation;
  if (!(t.z() > 0) || !(from.area > 0) || !(to.area > 0) || !(camera.fx > 0) || !(camera.fy > 0)) return pose;
  FramePose out = pose;
  const double z = t.z() * std::sqrt(from.area / to.area);
  const double u = camera.fx * t.x() / t.z() + camera.cx + (to.centroid.x() - from.centroid.x());
  const double v = camera.fy * t.y() / t.z() + camera.cy + (to.centroid.y() - from.centroid.y());
  out.translation = Eigen::Vector3d((u - camera.cx) * z / camera.fx, (v - camera.cy) * z / camera.fy, z);
  return out;
}

}  // namespace s3o
