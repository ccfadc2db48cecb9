// The skeleton: a tree of bones, each with a head (its joint with the parent), a tail and
// a radius, in canonical space. Shared by the coarse phase (which lifts it from the 2D
// skeleton), the articulation (skinning, kinematics) and the skeleton update (M-step).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace s3o {

struct Bone {
  std::string name;          // unique within the skeleton
  int parent = -1;           // index of the parent bone; -1 for the single root
  Eigen::Vector3d head = Eigen::Vector3d::Zero();  // joint with the parent, canonical space
  Eigen::Vector3d tail = Eigen::Vector3d::Zero();  // canonical space
  double radius = 0;         // thickness of the body around the bone, canonical units
};

// Bones in an order where every parent comes before its children; bones[0] is the root.
struct Skeleton {
  std::vector<Bone> bones;

  int size() const { return static_cast<int>(bones.size()); }
  // Throws Error unless this is a tree: one root at index 0, parents before children,
  // unique names, finite coordinates.
  void Check() const;
};

}  // namespace s3o
