#include "s3o/energies/pose_cache.h"

#include <string>

#include <opencv2/core/utility.hpp>

namespace s3o {

PoseCache::PoseCache(const Skeleton& skeleton, std::vector<FramePose*> poses)
    : skeleton_(skeleton), poses_(std::move(poses)), kinematics_(poses_.size()) {
  skeleton_.Check();
  for (size_t t = 0; t < poses_.size(); ++t) {
    if (!poses_[t]) throw InputError("frame " + std::to_string(t) + " has no pose");
    if (poses_[t]->num_bones() != skeleton_.size())
      throw InputError("the pose of frame " + std::to_string(t) + " has " +
                       std::to_string(poses_[t]->num_bones()) + " bones, the skeleton " +
                       std::to_string(skeleton_.size()));
  }
  update();
}

void PoseCache::PrepareForEvaluation(bool /*evaluate_jacobians*/, bool new_evaluation_point) {
  if (new_evaluation_point) update();
}

void PoseCache::update() {
  cv::parallel_for_(cv::Range(0, num_frames()), [&](const cv::Range& range) {
    for (int t = range.start; t < range.end; ++t)
      kinematics_[t].update(skeleton_, poses_[t]->translation.data(), poses_[t]->rotations.data());
  });
}

}  // namespace s3o
