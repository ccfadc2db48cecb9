// Models for the pipeline's tests (header-only).
#pragma once

#include <cmath>
#include <vector>

#include "s3o/pipeline/model.h"

namespace s3o::testing {

// A three-bone chain along x, a tube of vertices around it, a few frames of bending.
inline ArticulatedModel chain_model(int frames) {
  ArticulatedModel m;
  m.skeleton.bones = {{"root", -1, {0, 0, 0}, {0.5, 0, 0}, 0.1},
                      {"mid", 0, {0.5, 0, 0}, {1.0, 0, 0}, 0.1},
                      {"tip", 1, {1.0, 0, 0}, {1.5, 0, 0}, 0.1}};
  const int rings = 16, around = 6;
  m.vertices.resize(rings * around, 3);
  for (int i = 0; i < rings; ++i)
    for (int k = 0; k < around; ++k) {
      const double a = 2 * M_PI * k / around;
      m.vertices.row(i * around + k) << 1.5 * i / (rings - 1), 0.1 * std::cos(a), 0.1 * std::sin(a);
    }
  std::vector<Eigen::Vector3i> f;
  for (int i = 0; i + 1 < rings; ++i)
    for (int k = 0; k < around; ++k) {
      const int a = i * around + k, b = i * around + (k + 1) % around;
      f.push_back({a, b, b + around});
      f.push_back({a, b + around, a + around});
    }
  m.faces.resize(static_cast<int>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) m.faces.row(static_cast<int>(i)) = f[i].transpose();
  m.gaussians = gaussian_bones_from_skeleton(m.skeleton);
  m.weights = skinning_weights(m.vertices, m.gaussians);
  m.camera = PinholeCamera::from_focal(400, 320, 180);
  for (int t = 0; t < frames; ++t) {
    FramePose p(3);
    p.translation << -0.7, 0.1 * t, 4;
    p.rotations.row(0) << 0, 0.2 * t, 0;
    p.rotations.row(1) << 0, 0, 0.3 * t;
    p.rotations.row(2) << 0.1 * t, 0, -0.2 * t;
    m.poses.push_back(p);
  }
  m.canonical_frame = 1;
  return m;
}

}  // namespace s3o::testing
