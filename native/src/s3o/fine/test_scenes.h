// Synthetic scenes with known answers for the unit tests of the coarse fit and the fine
// phase only (header-only, never in the library): a quadruped coarse model (the coarse
// phase run on a drawn side view), posed and rendered to masks, with exact optical flow
// from the posed surface.
#pragma once

#include <cmath>
#include <memory>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "s3o/coarse/coarse_fit.h"
#include "s3o/coarse/coarse_shape.h"
#include "s3o/fine/energy_solve.h"
#include "s3o/pipeline/model.h"
#include "s3o/render/ray_scene.h"
#include "s3o/render/silhouette.h"
#include "s3o/skeleton2d/test_shapes.h"

namespace s3o::testing {

inline cv::Size scene_size() { return cv::Size(320, 200); }

// The coarse shape of a drawn quadruped's side view (built once per test process).
inline const CoarseShape& quadruped_shape() {
  static const CoarseShape shape = [] {
    Footage f;
    f.original_size = f.working_size = scene_size();
    f.frame_names = {"frame_0"};
    f.frames = {testing_shapes::quadruped_frame(scene_size(), 0, 0.5)};
    f.masks = {testing_shapes::quadruped(scene_size(), 0, 0.5)};
    f.bboxes = {cv::boundingRect(f.masks[0])};
    CoarseOptions options;
    options.mesh.target_vertices = 900;
    return build_coarse_shape(f, options);
  }();
  return shape;
}

// Footage of T frames of `size` (grey frames, empty masks) for the model's shapes.
inline Footage blank_footage(int T, cv::Size size = scene_size()) {
  Footage f;
  f.original_size = f.working_size = size;
  for (int t = 0; t < T; ++t) {
    f.frame_names.push_back("frame_" + std::to_string(t));
    f.frames.push_back(cv::Mat(size, CV_8UC3, cv::Scalar(128, 128, 128)));
    f.masks.push_back(cv::Mat::zeros(size, CV_8UC1));
    f.bboxes.emplace_back(0, 0, 0, 0);
  }
  return f;
}

// The quadruped as a model of T frames, every frame at the camera guess's pose.
inline ArticulatedModel quadruped_model(int T) {
  return coarse_model_from_shape(quadruped_shape(), blank_footage(T));
}

// Footage whose masks are the model's silhouettes.
inline Footage render_footage(const ArticulatedModel& model) {
  Footage f = blank_footage(model.num_frames(), cv::Size(model.camera.width, model.camera.height));
  for (int t = 0; t < model.num_frames(); ++t) {
    f.masks[t] = render_silhouette(posed_vertices(model, t), model.faces, model.camera);
    f.bboxes[t] = cv::boundingRect(f.masks[t]);
  }
  return f;
}

// Exact flow of the model's surface between consecutive frames: each pixel's surface
// point (ray cast) carried to the next frame by the posed vertices; reliable where that
// point is visible there. Background pixels do not move.
inline Flow exact_flow(const ArticulatedModel& model) {
  Flow flow;
  const int T = model.num_frames();
  const PinholeCamera& camera = model.camera;
  std::vector<Eigen::MatrixXd> posed(T);
  for (int t = 0; t < T; ++t) posed[t] = posed_vertices(model, t);
  std::vector<DepthRender> depth(T);
  for (int t = 0; t < T; ++t) depth[t] = render_depth(RayScene(posed[t], model.faces), camera);
  auto field = [&](int a, int b, cv::Mat* f, cv::Mat* valid) {
    *f = cv::Mat::zeros(camera.height, camera.width, CV_32FC2);
    *valid = cv::Mat(camera.height, camera.width, CV_8UC1, cv::Scalar(255));
    for (int y = 0; y < camera.height; ++y)
      for (int x = 0; x < camera.width; ++x) {
        const int face = depth[a].face.at<int>(y, x);
        if (face < 0) continue;
        const cv::Vec3f w = depth[a].barycentric.at<cv::Vec3f>(y, x);
        Eigen::Vector3d X = Eigen::Vector3d::Zero();
        for (int k = 0; k < 3; ++k) X += w[k] * posed[b].row(model.faces(face, k)).transpose();
        Eigen::Vector2d uv;
        if (!project(camera, X, &uv)) {
          valid->at<uint8_t>(y, x) = 0;
          continue;
        }
        f->at<cv::Vec2f>(y, x) = cv::Vec2f(static_cast<float>(uv.x() - (x + 0.5)), static_cast<float>(uv.y() - (y + 0.5)));
        const int u = static_cast<int>(std::floor(uv.x())), v = static_cast<int>(std::floor(uv.y()));
        const bool seen = u >= 0 && v >= 0 && u < camera.width && v < camera.height &&
                          depth[b].depth.at<float>(v, u) > 0 &&
                          std::abs(depth[b].depth.at<float>(v, u) - X.z()) < 0.02 * X.z();
        if (!seen) valid->at<uint8_t>(y, x) = 0;
      }
  };
  for (int t = 0; t + 1 < T; ++t) {
    cv::Mat f, fv, b, bv;
    field(t, t + 1, &f, &fv);
    field(t + 1, t, &b, &bv);
    flow.forward.push_back(f);
    flow.forward_valid.push_back(fv);
    flow.backward.push_back(b);
    flow.backward_valid.push_back(bv);
  }
  return flow;
}

// Footage whose masks are the model's silhouettes and whose frames show its surface
// painted with `colours` (N x 3 BGR, 0-255, one per canonical vertex, interpolated over
// each face) on a grey background.
inline Footage coloured_footage(const ArticulatedModel& model, const Eigen::MatrixXd& colours) {
  Footage f = render_footage(model);
  const PinholeCamera& camera = model.camera;
  for (int t = 0; t < model.num_frames(); ++t) {
    const DepthRender d = render_depth(RayScene(posed_vertices(model, t), model.faces), camera);
    for (int y = 0; y < camera.height; ++y)
      for (int x = 0; x < camera.width; ++x) {
        const int face = d.face.at<int>(y, x);
        if (face < 0) continue;
        const cv::Vec3f w = d.barycentric.at<cv::Vec3f>(y, x);
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        for (int k = 0; k < 3; ++k) c += w[k] * colours.row(model.faces(face, k)).transpose();
        f.frames[t].at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uint8_t>(c[0]), cv::saturate_cast<uint8_t>(c[1]),
                                                     cv::saturate_cast<uint8_t>(c[2]));
      }
  }
  return f;
}

// Stripes of colour around the body and along it (BGR, 0-255), so that a turn about any
// axis changes what the frame shows.
inline Eigen::MatrixXd striped_colours(const ArticulatedModel& model) {
  const Eigen::MatrixXd& V = model.vertices;
  const double extent = (V.colwise().maxCoeff() - V.colwise().minCoeff()).maxCoeff();
  const double k = 2 * M_PI * 6 / std::max(extent, 1e-9);  // six periods over the body
  Eigen::MatrixXd c(V.rows(), 3);
  for (int n = 0; n < V.rows(); ++n) {
    c(n, 0) = 128 + 110 * std::sin(k * V(n, 2));
    c(n, 1) = 128 + 110 * std::sin(k * V(n, 0) + 1.0);
    c(n, 2) = 128 + 110 * std::sin(k * V(n, 1) + 2.0);
  }
  return c;
}

inline double model_iou(const ArticulatedModel& model, const Footage& footage, int t) {
  const cv::Mat s = render_silhouette(posed_vertices(model, t), model.faces, model.camera);
  const cv::Mat a = s != 0, b = footage.masks[t] != 0;
  const double inter = cv::countNonZero(a & b), uni = cv::countNonZero(a | b);
  return uni > 0 ? inter / uni : 1.0;
}

// The index of the first bone whose name starts with `prefix`, or -1.
inline int bone_named(const Skeleton& s, const std::string& prefix) {
  for (int b = 0; b < s.size(); ++b)
    if (s.bones[b].name.rfind(prefix, 0) == 0) return b;
  return -1;
}

// Frame 0 of `state` with bone `bone` turned by the angle-axis `rotation`, then three
// rounds of solve_energy on frame 0's whole motion: returns the bone's rotation left and,
// when `blocks` is given, the first round's residual blocks.
inline Eigen::Vector3d solved_rotation(FitState state, const Observations& obs, const EnergyOptions& energy,
                                       int bone, const Eigen::Vector3d& rotation, int* blocks = nullptr) {
  state.poses[0].rotations.row(bone) = rotation.transpose();
  SolveRequest request;
  request.frames = {0};
  request.motion = {FrameMotion::kFull};
  for (int round = 0; round < 3; ++round) {
    request.offset = round;
    const SolveReport r = solve_energy(state, obs, energy, request);
    if (round == 0 && blocks) *blocks = r.residual_blocks;
  }
  return state.poses[0].rotations.row(bone).transpose();
}

// As solved_rotation, with bone `bone` twisted about its own axis by `angle` radians:
// returns the twist left (the bone's rotation angle).
inline double solved_twist(const FitState& state, const Observations& obs, const EnergyOptions& energy, int bone,
                           double angle, int* blocks = nullptr) {
  const Bone& b = state.skeleton.bones.at(bone);
  return solved_rotation(state, obs, energy, bone, angle * (b.tail - b.head).normalized(), blocks).norm();
}

}  // namespace s3o::testing
