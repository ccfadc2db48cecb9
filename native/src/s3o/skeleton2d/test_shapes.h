// Shapes drawn for the unit tests of the 2D skeleton and the coarse phase (header-only,
// so it never enters the library): a walking quadruped made of 3D capsules seen from any
// yaw, and boundary noise.
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <opencv2/imgproc.hpp>

namespace s3o::testing_shapes {

struct Capsule3 {
  Eigen::Vector3d a, b;  // body frame: x forward, y up, z to the animal's left; pixels
  double r;
  cv::Scalar colour;     // BGR
};

// A walking quadruped: torso, neck, head, tail and four legs in mid-stride, so that a
// side view shows four separate legs. Left and right legs share a colour. Parts: torso,
// neck, head, tail, then the four legs.
inline std::vector<Capsule3> quadruped_parts(double leg_radius = 12) {
  const cv::Scalar torso(60, 110, 170), leg(40, 70, 110), head(90, 150, 200), tail(30, 30, 30);
  std::vector<Capsule3> parts = {
      {{-110, 0, 0}, {110, 0, 0}, 50, torso},
      {{100, 10, 0}, {150, 70, 0}, 22, head},
      {{150, 70, 0}, {200, 60, 0}, 28, head},
      {{-110, 10, 0}, {-200, 60, 0}, 7, tail},
  };
  for (double side : {1.0, -1.0})
    for (double x : {90.0, -90.0})
      parts.push_back({{x, -20, 30 * side}, {x + 35 * side, -160, 30 * side}, leg_radius, leg});
  return parts;
}

// Image point of a body-frame point seen with the animal turned by `yaw` radians about
// the vertical (0 = side view, facing right), orthographic, centred in `size`.
inline cv::Point2d project(const Eigen::Vector3d& p, double yaw, cv::Size size) {
  const double x = p.x() * std::cos(yaw) + p.z() * std::sin(yaw);
  return cv::Point2d(size.width / 2.0 + x, size.height * 0.425 - p.y());
}

// Mask (CV_8UC1 0/255) of the quadruped at `yaw`, scaled by `scale` about the centre.
inline cv::Mat quadruped(cv::Size size, double yaw = 0, double scale = 1, double leg_radius = 12) {
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
  for (const auto& c : quadruped_parts(leg_radius)) {
    const cv::Point2d a = project(c.a * scale, yaw, size), b = project(c.b * scale, yaw, size);
    cv::line(mask, a, b, 255, static_cast<int>(std::lround(2 * c.r * scale)), cv::LINE_8);
  }
  return mask;
}

// Colour frame (CV_8UC3) of the same drawing, parts in their colours far to near, on a
// grey background.
inline cv::Mat quadruped_frame(cv::Size size, double yaw = 0, double scale = 1, double leg_radius = 12) {
  cv::Mat frame(size, CV_8UC3, cv::Scalar(128, 128, 128));
  auto parts = quadruped_parts(leg_radius);
  // Far parts first (painter's order): depth grows with -x sin(yaw) + z cos(yaw) toward us.
  std::stable_sort(parts.begin(), parts.end(), [&](const Capsule3& p, const Capsule3& q) {
    auto depth = [&](const Capsule3& c) {
      const Eigen::Vector3d m = 0.5 * (c.a + c.b);
      return -m.x() * std::sin(yaw) + m.z() * std::cos(yaw);
    };
    return depth(p) < depth(q);
  });
  for (const auto& c : parts) {
    const cv::Point2d a = project(c.a * scale, yaw, size), b = project(c.b * scale, yaw, size);
    cv::line(frame, a, b, c.colour, static_cast<int>(std::lround(2 * c.r * scale)), cv::LINE_8);
  }
  return frame;
}

// Where the limbs end in the side view: four feet, the head's tip, the tail's tip.
inline std::vector<cv::Point2d> quadruped_tips(cv::Size size) {
  std::vector<cv::Point2d> tips;
  const auto parts = quadruped_parts();
  for (size_t i = 2; i < parts.size(); ++i) tips.push_back(project(parts[i].b, 0, size));
  return tips;
}

// Boundary noise: discs of radius 1..amplitude pixels added or cut at random points of
// the outline (seeded, so tests are repeatable).
inline cv::Mat roughen(const cv::Mat& mask, int amplitude, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  cv::Mat out = mask.clone();
  std::uniform_int_distribution<int> radius(1, std::max(1, amplitude));
  for (const auto& contour : contours)
    for (size_t i = 0; i < contour.size(); i += 3)
      cv::circle(out, contour[i], radius(rng), (rng() & 1) ? 255 : 0, cv::FILLED);
  return out;
}

}  // namespace s3o::testing_shapes
