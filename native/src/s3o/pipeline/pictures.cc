#include "s3o/pipeline/pictures.h"

#include <opencv2/imgproc.hpp>

#include "s3o/render/silhouette.h"

namespace s3o {

double silhouette_iou(const ArticulatedModel& model, int t, const cv::Mat& mask) {
  const cv::Mat sil = render_silhouette(posed_vertices(model, t), model.faces, model.camera);
  const double inter = cv::countNonZero(sil & mask), uni = cv::countNonZero(sil | mask);
  return uni > 0 ? inter / uni : 1.0;
}

cv::Mat draw_model_overlay(const ArticulatedModel& model, int t, const cv::Mat& frame,
                           const cv::Mat& mask, const std::string& caption) {
  cv::Mat out = frame.clone();
  const Eigen::MatrixXd V = posed_vertices(model, t);
  const cv::Mat sil = render_silhouette(V, model.faces, model.camera);
  cv::Mat tint(out.size(), out.type(), cv::Scalar(255, 120, 40));
  cv::Mat blended;
  cv::addWeighted(out, 0.55, tint, 0.45, 0, blended);
  blended.copyTo(out, sil);
  auto outline = [&out](const cv::Mat& m, const cv::Scalar& colour) {
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(m.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::drawContours(out, contours, -1, colour, 1, cv::LINE_AA);
  };
  outline(sil, cv::Scalar(255, 200, 0));
  if (!mask.empty()) outline(mask, cv::Scalar(0, 220, 0));
  const auto G = bone_transforms(model.skeleton, model.poses.at(t));
  for (int b = 0; b < model.skeleton.size(); ++b) {
    const Bone& bone = model.skeleton.bones[b];
    Eigen::Vector2d h, e;
    const Eigen::Vector3d head = (G[b] * bone.head.homogeneous()).head<3>();
    const Eigen::Vector3d tail = (G[b] * bone.tail.homogeneous()).head<3>();
    if (!project(model.camera, head, &h) || !project(model.camera, tail, &e)) continue;
    cv::line(out, cv::Point2d(h.x(), h.y()), cv::Point2d(e.x(), e.y()), cv::Scalar(255, 255, 255), 2,
             cv::LINE_AA);
    cv::circle(out, cv::Point2d(h.x(), h.y()), 3, cv::Scalar(0, 0, 255), cv::FILLED, cv::LINE_AA);
  }
  if (!caption.empty())
    cv::putText(out, caption, cv::Point(6, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255),
                1, cv::LINE_AA);
  return out;
}

}  // namespace s3o
