#include "s3o/skeleton_update/debug_pictures.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/imgproc.hpp>

#include "s3o/articulation/kinematics.h"
#include "s3o/articulation/skinning.h"
#include "s3o/core/error.h"
#include "s3o/render/camera.h"
#include "s3o/render/ray_scene.h"

namespace s3o {

namespace {

cv::Mat canvas(const cv::Mat& frame, const ArticulatedModel& model, int t) {
  model.Check();
  if (t < 0 || t >= model.num_frames())
    throw InputError("frame " + std::to_string(t) + " is not in the model");
  const cv::Size size(model.camera.width, model.camera.height);
  if (frame.empty()) return cv::Mat::zeros(size, CV_8UC3);
  if (frame.type() != CV_8UC3 || frame.size() != size)
    throw InputError("the picture to draw on must be a colour image of the camera's size");
  return frame.clone();
}

void draw_bones(cv::Mat* image, const ArticulatedModel& model, int t, int thickness) {
  const std::vector<Eigen::Matrix4d> G = bone_transforms(model.skeleton, model.poses[t]);
  const int shift = 4;  // sub-pixel drawing
  auto point = [&](const Eigen::Matrix4d& g, const Eigen::Vector3d& x, cv::Point* p) {
    Eigen::Vector2d uv;
    const Eigen::Vector3d X = (g * x.homogeneous()).head<3>();
    if (!project(model.camera, X, &uv) || !uv.allFinite() || uv.cwiseAbs().maxCoeff() > 1e6)
      return false;
    *p = cv::Point(static_cast<int>(std::lround(uv.x() * (1 << shift))),
                   static_cast<int>(std::lround(uv.y() * (1 << shift))));
    return true;
  };
  // A child whose joint is off its parent's segment (a leg hanging from the side of the
  // body) is linked to the nearest point of that segment by a thin line, so that the
  // picture shows which bone each one hangs from.
  for (int b = 0; b < model.skeleton.size(); ++b) {
    const Bone& bone = model.skeleton.bones[b];
    if (bone.parent < 0) continue;
    const Bone& up = model.skeleton.bones[bone.parent];
    const Eigen::Vector3d d = up.tail - up.head;
    const double s = d.squaredNorm() > 1e-24
                         ? std::clamp((bone.head - up.head).dot(d) / d.squaredNorm(), 0.0, 1.0)
                         : 0.0;
    const Eigen::Vector3d q = up.head + s * d;
    cv::Point h, a;
    if ((q - bone.head).norm() <= 1e-9 * std::max(1.0, d.norm())) continue;
    if (!point(G[b], bone.head, &h) || !point(G[bone.parent], q, &a)) continue;
    cv::line(*image, a, h, cv::Scalar(255, 255, 255), 1, cv::LINE_AA, shift);
  }
  for (int b = 0; b < model.skeleton.size(); ++b) {
    const Bone& bone = model.skeleton.bones[b];
    cv::Point h, e;
    if (!point(G[b], bone.head, &h) || !point(G[b], bone.tail, &e)) continue;
    cv::line(*image, h, e, cv::Scalar(0, 0, 0), thickness + 2, cv::LINE_AA, shift);
    cv::line(*image, h, e, bone_color(b), thickness, cv::LINE_AA, shift);
  }
  for (int b = 0; b < model.skeleton.size(); ++b) {
    cv::Point h;
    if (point(G[b], model.skeleton.bones[b].head, &h))
      cv::circle(*image, h, (thickness + 1) << shift, cv::Scalar(255, 255, 255), cv::FILLED,
                 cv::LINE_AA, shift);
  }
}

}  // namespace

cv::Scalar bone_color(int b) {
  // Golden-angle hues: neighbours in the index order get far-apart colours.
  const double hue = std::fmod(b * 137.50776, 360.0);
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue / 2, b % 2 ? 170 : 235, b % 3 == 2 ? 200 : 255));
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

cv::Mat draw_skeleton(const cv::Mat& frame, const ArticulatedModel& model, int t) {
  cv::Mat image = canvas(frame, model, t);
  image *= 0.75;  // let the bones stand out
  draw_bones(&image, model, t, 2);
  cv::putText(image, std::to_string(model.skeleton.size()) + " bones", cv::Point(8, 20),
              cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return image;
}

cv::Mat draw_bone_regions(const cv::Mat& frame, const ArticulatedModel& model, int t,
                          double alpha) {
  cv::Mat image = canvas(frame, model, t);
  const Eigen::MatrixXd X = posed_vertices(model, t);
  const RayScene scene(X, model.faces);
  const DepthRender render = render_depth(scene, model.camera);
  const std::vector<int> strongest = dominant_bones(model.weights);
  std::vector<cv::Vec3b> colors(model.skeleton.size());
  for (int b = 0; b < model.skeleton.size(); ++b) {
    const cv::Scalar c = bone_color(b);
    colors[b] = cv::Vec3b(static_cast<uint8_t>(c[0]), static_cast<uint8_t>(c[1]),
                          static_cast<uint8_t>(c[2]));
  }
  const double a = std::clamp(alpha, 0.0, 1.0);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      const int f = render.face.at<int>(y, x);
      if (f < 0) continue;
      const cv::Vec3f w = render.barycentric.at<cv::Vec3f>(y, x);
      const int k = w[0] >= w[1] && w[0] >= w[2] ? 0 : (w[1] >= w[2] ? 1 : 2);
      const cv::Vec3b c = colors[strongest[model.faces(f, k)]];
      cv::Vec3b& p = image.at<cv::Vec3b>(y, x);
      for (int i = 0; i < 3; ++i) p[i] = cv::saturate_cast<uint8_t>(a * c[i] + (1 - a) * p[i]);
    }
  draw_bones(&image, model, t, 1);
  return image;
}

}  // namespace s3o
