// Skeletons with known structure for the unit tests only (header-only, never in the library).
#pragma once

#include <random>
#include <string>

#include "s3o/articulation/kinematics.h"
#include "s3o/articulation/skeleton.h"

namespace s3o::testing {

// A straight chain of `n` unit bones along +x from the origin.
inline Skeleton chain_skeleton(int n, double radius = 0.2) {
  Skeleton s;
  for (int b = 0; b < n; ++b) {
    Bone bone;
    bone.name = "bone" + std::to_string(b);
    bone.parent = b - 1;
    bone.head = Eigen::Vector3d(b, 0, 0);
    bone.tail = Eigen::Vector3d(b + 1, 0, 0);
    bone.radius = radius;
    s.bones.push_back(bone);
  }
  return s;
}

// A random tree of `n` bones: each bone's head lies on the second half of its parent.
inline Skeleton random_skeleton(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1), f(0, 1);
  Skeleton s;
  for (int b = 0; b < n; ++b) {
    Bone bone;
    bone.name = "b" + std::to_string(b);
    bone.parent = b == 0 ? -1 : static_cast<int>(f(rng) * b);
    if (b == 0) {
      bone.head = Eigen::Vector3d(u(rng), u(rng), u(rng));
    } else {
      const Bone& p = s.bones[bone.parent];
      bone.head = p.head + (0.5 + 0.5 * f(rng)) * (p.tail - p.head);
    }
    bone.tail = bone.head + Eigen::Vector3d(u(rng), u(rng), u(rng));
    bone.radius = 0.1;
    s.bones.push_back(bone);
  }
  return s;
}

// Random rotations up to `scale` radians per axis, the root about 5 units in front of the camera.
inline FramePose random_pose(int num_bones, std::mt19937& rng, double scale = 1.5) {
  std::uniform_real_distribution<double> u(-scale, scale);
  FramePose p(num_bones);
  for (int b = 0; b < num_bones; ++b) p.rotations.row(b) << u(rng), u(rng), u(rng);
  p.translation << u(rng), u(rng), 5 + u(rng);
  return p;
}

// Uniform entries in [-1, 1] from a seeded generator (Eigen's Random is std::rand).
inline Eigen::MatrixXd random_matrix(int rows, int cols, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::MatrixXd M(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) M(i, j) = u(rng);
  return M;
}

}  // namespace s3o::testing
