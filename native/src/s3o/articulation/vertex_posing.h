// The posing of one vertex inside a Ceres autodiff functor: its camera-space position
//   X^t = sum_k w_k G_{b_k}(pose) X^0
// as a function of only the parameters it depends on: the root translation, the
// rotations of its (at most 4) skin bones and of all their ancestors, and its canonical
// position. Keeping the chain short keeps the Jets small (a paw depends on the root, the
// spine and its leg, not on the other legs).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "s3o/articulation/kinematics.h"
#include "s3o/articulation/skeleton.h"
#include "s3o/articulation/skinning.h"

namespace s3o {

class VertexPosing {
 public:
  VertexPosing() = default;
  // Throws Error for an invalid skeleton, InputError for a skin row with no bones or a
  // bone index out of range.
  VertexPosing(const Skeleton& skeleton, const SkinRow& skin);

  // The bones whose rotations move this vertex, ascending (so the root, 0, comes first and
  // every parent before its children).
  const std::vector<int>& bones() const { return bones_; }
  int num_bones() const { return static_cast<int>(bones_.size()); }
  // The skin: skin_count() entries, each a position in bones() and a weight.
  int skin_count() const { return skin_count_; }
  int skin_slot(int k) const { return skin_slot_[k]; }
  double skin_weight(int k) const { return skin_weight_[k]; }
  // Bit k is set when skin entry k's bone is bones()[slot] or one of its descendants, i.e.
  // when the rotation of bones()[slot] moves that entry.
  unsigned subtree_mask(int slot) const { return subtree_mask_[slot]; }

  // translation: the frame's root translation (3); rotations[k]: the angle-axis of bone
  // bones()[k] (3); x: canonical position (3); y: camera-space position (3).
  template <typename T>
  void operator()(const T* translation, const T* const* rotations, const T* x, T* y) const {
    std::vector<RigidTransform<T>> G(bones_.size());
    root_transform(rotations[0], translation, &G[0]);
    for (size_t k = 1; k < bones_.size(); ++k)
      child_transform(G[parent_slot_[k]], rotations[k], heads_[k].data(), &G[k]);
    for (int i = 0; i < 3; ++i) y[i] = T(0);
    for (int k = 0; k < skin_count_; ++k) {
      T p[3];
      transform_point(G[skin_slot_[k]], x, p);
      for (int i = 0; i < 3; ++i) y[i] += T(skin_weight_[k]) * p[i];
    }
  }

 private:
  std::vector<int> bones_;         // bone indices, ascending
  std::vector<int> parent_slot_;   // position of each bone's parent in bones_ (-1 for root)
  std::vector<Eigen::Vector3d> heads_;
  std::vector<unsigned> subtree_mask_;
  int skin_count_ = 0;
  int skin_slot_[4] = {0, 0, 0, 0};  // positions in bones_ of the skin bones
  double skin_weight_[4] = {0, 0, 0, 0};
};

// One VertexPosing per vertex.
std::vector<VertexPosing> vertex_posings(const Skeleton& skeleton,
                                         const std::vector<SkinRow>& skin);

}  // namespace s3o
