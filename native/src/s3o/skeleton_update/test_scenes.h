// Scenes with known answers for the skeleton update's tests only (header-only, never in
// the library): tube meshes around bones, articulated models on them, and the exact
// optical flow of a posed mesh between consecutive frames.
#pragma once

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/imgproc.hpp>

#include "s3o/articulation/skinning.h"
#include "s3o/articulation/test_skeletons.h"
#include "s3o/flow/flow.h"
#include "s3o/footage/footage.h"
#include "s3o/pipeline/model.h"
#include "s3o/render/ray_scene.h"

namespace s3o::testing {

// Appends a closed tube of radius r from a to b (rings along it, flat caps), triangles
// counter-clockwise seen from outside.
inline void append_tube(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r, int rings,
                        int segments, Eigen::MatrixXd* V, Eigen::MatrixXi* F) {
  const Eigen::Vector3d u = (b - a).normalized();
  int least = 0;
  u.cwiseAbs().minCoeff(&least);
  const Eigen::Vector3d v = u.cross(Eigen::Vector3d::Unit(least)).normalized(), w = u.cross(v);
  const int base = static_cast<int>(V->rows());
  const int n_ring = rings + 1;
  V->conservativeResize(base + n_ring * segments + 2, 3);
  for (int i = 0; i < n_ring; ++i)
    for (int j = 0; j < segments; ++j) {
      const double phi = 2 * M_PI * j / segments;
      V->row(base + i * segments + j) =
          (a + (b - a) * (double(i) / rings) + r * (std::cos(phi) * v + std::sin(phi) * w)).transpose();
    }
  const int c0 = base + n_ring * segments, c1 = c0 + 1;
  V->row(c0) = a.transpose();
  V->row(c1) = b.transpose();
  auto at = [&](int i, int j) { return base + i * segments + (j % segments); };
  const int f0 = static_cast<int>(F->rows());
  F->conservativeResize(f0 + 2 * rings * segments + 2 * segments, 3);
  int f = f0;
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      F->row(f++) << at(i, j), at(i, j + 1), at(i + 1, j + 1);
      F->row(f++) << at(i, j), at(i + 1, j + 1), at(i + 1, j);
    }
  for (int j = 0; j < segments; ++j) {
    F->row(f++) << c0, at(0, j + 1), at(0, j);
    F->row(f++) << c1, at(rings, j), at(rings, j + 1);
  }
}

// A model on `skeleton` with mesh (V, F), Gaussians and weights from the skeleton, a camera
// of 320 x 240 pixels and T rest poses 6 units in front of the camera, centred.
inline ArticulatedModel model_on(const Skeleton& skeleton, const Eigen::MatrixXd& V,
                                 const Eigen::MatrixXi& F, int T,
                                 const SkinningOptions& skinning = {}) {
  ArticulatedModel m;
  m.skeleton = skeleton;
  m.vertices = V;
  m.faces = F;
  m.gaussians = gaussian_bones_from_skeleton(skeleton, skinning);
  m.weights = skinning_weights(V, m.gaussians, skinning);
  m.camera = PinholeCamera::from_focal(300, 320, 240);
  const Eigen::Vector3d centre = 0.5 * (V.colwise().minCoeff() + V.colwise().maxCoeff()).transpose();
  for (int t = 0; t < T; ++t) {
    FramePose p(skeleton.size());
    p.translation = Eigen::Vector3d(0, 0, 6) - centre;
    m.poses.push_back(p);
  }
  return m;
}

// Appends a bone to a test skeleton.
inline void add_bone(Skeleton* s, const std::string& name, int parent, const Eigen::Vector3d& head,
                     const Eigen::Vector3d& tail, double radius) {
  Bone b;
  b.name = name;
  b.parent = parent;
  b.head = head;
  b.tail = tail;
  b.radius = radius;
  s->bones.push_back(b);
}

// A model on `skeleton` (T rest poses, model_on) with a tube of radius r around every bone.
inline ArticulatedModel tube_model(const Skeleton& skeleton, double r, int rings, int segments,
                                   int T) {
  Eigen::MatrixXd V(0, 3);
  Eigen::MatrixXi F(0, 3);
  for (const Bone& b : skeleton.bones) append_tube(b.head, b.tail, r, rings, segments, &V, &F);
  return model_on(skeleton, V, F, T);
}

// A straight chain of n unit bones along +x with one tube around all of it.
inline ArticulatedModel chain_model(int n, int T, double radius = 0.2,
                                    const SkinningOptions& skinning = {}) {
  Eigen::MatrixXd V(0, 3);
  Eigen::MatrixXi F(0, 3);
  append_tube(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(n, 0, 0), radius, 12 * n, 16, &V, &F);
  return model_on(chain_skeleton(n, radius), V, F, T, skinning);
}

// A model on a random tree of n bones with a tube around every bone and random poses.
inline ArticulatedModel random_model(int n, int T, std::mt19937& rng) {
  ArticulatedModel m = tube_model(random_skeleton(n, rng), 0.1, 6, 8, T);
  for (int t = 0; t < T; ++t) m.poses[t] = random_pose(n, rng, 0.8);
  return m;
}

// The exact forward flow of posed meshes: frame t's pixels that see the mesh move to where
// their surface point is in frame t + 1 (valid there); other pixels take the flow of the
// nearest seen pixel (not valid). Also the masks (the silhouettes of every frame).
inline void exact_flow(const std::vector<Eigen::MatrixXd>& posed, const Eigen::MatrixXi& F,
                       const PinholeCamera& camera, Flow* flow, std::vector<cv::Mat>* masks) {
  const int T = static_cast<int>(posed.size());
  flow->forward.clear();
  flow->forward_valid.clear();
  masks->clear();
  for (int t = 0; t < T; ++t) {
    const RayScene scene(posed[t], F);
    const DepthRender r = render_depth(scene, camera);
    cv::Mat mask = r.face >= 0;
    masks->push_back(mask);
    if (t + 1 == T) break;
    cv::Mat f(mask.size(), CV_32FC2, cv::Scalar(0, 0));
    for (int y = 0; y < mask.rows; ++y)
      for (int x = 0; x < mask.cols; ++x) {
        const int face = r.face.at<int>(y, x);
        if (face < 0) continue;
        const cv::Vec3f w = r.barycentric.at<cv::Vec3f>(y, x);
        Eigen::Vector3d X = Eigen::Vector3d::Zero();
        for (int k = 0; k < 3; ++k) X += w[k] * posed[t + 1].row(F(face, k)).transpose();
        Eigen::Vector2d uv;
        if (!project(camera, X, &uv)) continue;
        f.at<cv::Vec2f>(y, x) = cv::Vec2f(float(uv.x() - (x + 0.5)), float(uv.y() - (y + 0.5)));
      }
    // Off the mesh: the nearest seen pixel's flow, so that bilinear sampling at the rim
    // does not mix in zeros.
    cv::Mat distance, labels;
    cv::distanceTransform(~mask, distance, labels, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_PIXEL);
    std::vector<cv::Vec2f> by_label(mask.total() + 1, cv::Vec2f(0, 0));
    for (int y = 0; y < mask.rows; ++y)
      for (int x = 0; x < mask.cols; ++x)
        if (mask.at<uint8_t>(y, x)) by_label[labels.at<int>(y, x)] = f.at<cv::Vec2f>(y, x);
    for (int y = 0; y < mask.rows; ++y)
      for (int x = 0; x < mask.cols; ++x)
        if (!mask.at<uint8_t>(y, x)) f.at<cv::Vec2f>(y, x) = by_label[labels.at<int>(y, x)];
    flow->forward.push_back(f);
    flow->forward_valid.push_back(mask.clone());
  }
}

// Footage (grey frames, the masks) and flow of a model's own posed frames.
inline void footage_of(const ArticulatedModel& m, Footage* footage, Flow* flow) {
  std::vector<Eigen::MatrixXd> posed;
  for (int t = 0; t < m.num_frames(); ++t) posed.push_back(posed_vertices(m, t));
  exact_flow(posed, m.faces, m.camera, flow, &footage->masks);
  const cv::Size size(m.camera.width, m.camera.height);
  footage->original_size = footage->working_size = size;
  footage->frames.assign(m.num_frames(), cv::Mat(size, CV_8UC3, cv::Scalar(90, 90, 90)));
  footage->frame_names.clear();
  for (int t = 0; t < m.num_frames(); ++t) footage->frame_names.push_back(std::to_string(t));
}

}  // namespace s3o::testing
