#include "s3o/fine/debug_pictures.h"

#include <string>

#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/render/silhouette.h"

namespace s3o {

cv::Mat draw_model_overlay(const cv::Mat& frame, const cv::Mat& mask, const ArticulatedModel& model, int t) {
  if (frame.empty() || frame.type() != CV_8UC3 || frame.cols != model.camera.width || frame.rows != model.camera.height)
    throw InputError("a frame to draw on must be an 8-bit colour image at the model's working resolution");
  if (t < 0 || t >= model.num_frames()) throw InputError("frame " + std::to_string(t) + " is not in the model");
  const Eigen::MatrixXd P = posed_vertices(model, t);
  const cv::Mat silhouette = render_silhouette(P, model.faces, model.camera);
  cv::Mat img = frame.clone();
  cv::Mat tint(img.size(), CV_8UC3, cv::Scalar(255, 160, 0)), blended;
  cv::addWeighted(img, 0.55, tint, 0.45, 0, blended);
  blended.copyTo(img, silhouette);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(silhouette, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  cv::drawContours(img, contours, -1, cv::Scalar(255, 255, 0), 1, cv::LINE_AA);
  if (!mask.empty() && mask.size() == frame.size() && mask.type() == CV_8UC1) {
    contours.clear();
    cv::findContours(mask != 0, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::drawContours(img, contours, -1, cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
  }
  const std::vector<Eigen::Matrix4d> G = bone_transforms(model.skeleton, model.poses[t]);
  for (int b = 0; b < model.skeleton.size(); ++b) {
    const Bone& bone = model.skeleton.bones[b];
    const Eigen::Vector3d h = G[b].topLeftCorner<3, 3>() * bone.head + G[b].topRightCorner<3, 1>();
    const Eigen::Vector3d e = G[b].topLeftCorner<3, 3>() * bone.tail + G[b].topRightCorner<3, 1>();
    Eigen::Vector2d uh, ue;
    if (!project(model.camera, h, &uh) || !project(model.camera, e, &ue)) continue;
    if (uh.cwiseAbs().maxCoeff() > 1e5 || ue.cwiseAbs().maxCoeff() > 1e5) continue;
    cv::line(img, cv::Point2d(uh.x(), uh.y()), cv::Point2d(ue.x(), ue.y()), cv::Scalar(0, 255, 0), 2, cv::LINE_AA);
    cv::circle(img, cv::Point2d(uh.x(), uh.y()), 3, cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);
  }
  return img;
}

}  // namespace s3o
