#include "s3o/articulation/vertex_posing.h"

#include <algorithm>
#include <string>

#include "s3o/core/error.h"

namespace s3o {

VertexPosing::VertexPosing(const Skeleton& skeleton, const SkinRow& skin) {
  skeleton.Check();
  const int B = skeleton.size();
  if (skin.count < 1 || skin.count > 4)
    throw InputError("a vertex must have between 1 and 4 skin bones");
  std::vector<char> used(B, 0);
  for (int k = 0; k < skin.count; ++k) {
    const int b = skin.bone[k];
    if (b < 0 || b >= B)
      throw InputError("skin bone " + std::to_string(b) + " is not a bone of the skeleton");
    for (int a = b; a >= 0; a = skeleton.bones[a].parent) used[a] = 1;
  }
  std::vector<int> slot(B, -1);
  for (int b = 0; b < B; ++b) {
    if (!used[b]) continue;
    slot[b] = static_cast<int>(bones_.size());
    bones_.push_back(b);
    parent_slot_.push_back(b == 0 ? -1 : slot[skeleton.bones[b].parent]);
    heads_.push_back(skeleton.bones[b].head);
  }
  skin_count_ = skin.count;
  subtree_mask_.assign(bones_.size(), 0u);
  for (int k = 0; k < skin.count; ++k) {
    skin_slot_[k] = slot[skin.bone[k]];
    skin_weight_[k] = skin.weight[k];
    for (int a = skin.bone[k]; a >= 0; a = skeleton.bones[a].parent) subtree_mask_[slot[a]] |= 1u << k;
  }
}

std::vector<VertexPosing> vertex_posings(const Skeleton& skeleton,
                                         const std::vector<SkinRow>& skin) {
  std::vector<VertexPosing> out;
  out.reserve(skin.size());
  for (const SkinRow& row : skin) out.emplace_back(skeleton, row);
  return out;
}

}  // namespace s3o
