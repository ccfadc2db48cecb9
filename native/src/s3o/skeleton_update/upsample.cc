#include "s3o/skeleton_update/upsample.h"

#include <numeric>

namespace s3o {

SkeletonEdit upsample_skeleton(const ArticulatedModel& model, const SkeletonUpdateOptions& options) {
  options.Check();
  model.Check();
  const int k = options.upsample_sections;
  std::vector<BoneSplit> splits;
  int bones = model.skeleton.size();
  if (k >= 2)
    for (int b = 0; b < model.skeleton.size(); ++b) {
      if (bones + (k - 1) > options.max_bones) break;
      const Bone& bone = model.skeleton.bones[b];
      if (!((bone.tail - bone.head).norm() > 1e-12)) continue;
      BoneSplit s;
      s.bone = b;
      for (int i = 0; i <= k; ++i)
        s.joints.push_back(bone.head + (bone.tail - bone.head) * (static_cast<double>(i) / k));
      s.joints.back() = bone.tail;
      splits.push_back(s);
      bones += k - 1;
    }
  if (splits.empty()) {
    SkeletonEdit edit;
    edit.model = model;
    edit.origin.resize(model.skeleton.size());
    std::iota(edit.origin.begin(), edit.origin.end(), 0);
    return edit;
  }
  SkeletonEdit edit = split_bones(model, splits, options);
  for (std::string& line : edit.changes) line = "upsampled: " + line;
  return edit;
}

}  // namespace s3o
