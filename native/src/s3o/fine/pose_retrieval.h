// Pose retrieval: where the tracking has lost the subject (a leg swung further in one frame
// than a start from the neighbour can follow, a body turned behind an occluder), a pose the
// clip has already shown is tried instead, as one more of the hypotheses LASR keeps the best
// of. Candidates are the tracked frames whose silhouettes have the most similar shape; each
// is moved to where this frame's silhouette is and as large, solved, and kept when it agrees
// with the frame better (fine/hypotheses.h's frame_agreement).
// A silhouette's shape is its mask seen through a window centred on its centroid and scaled
// by the square root of its area, so that it does not depend on where the subject stands or
// how near it is.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "s3o/articulation/kinematics.h"
#include "s3o/render/camera.h"

namespace s3o {

struct SilhouetteShape {
  cv::Mat picture;        // CV_8UC1 kShapeSize x kShapeSize, 0 / 255; empty for an empty mask
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();  // pixels of the mask
  double area = 0;                                      // foreground pixels
};

constexpr int kShapeSize = 64;
// The window's half width over the square root of the area: a body four times as long as it
// is thick still fits in it.
constexpr double kShapeWindow = 1.5;

// The shape of a mask (CV_8UC1, nonzero = foreground).
SilhouetteShape silhouette_shape(const cv::Mat& mask);

// IoU of two shapes' pictures: 1 for the same silhouette anywhere and at any size, 0 when
// either is empty.
double shape_similarity(const SilhouetteShape& a, const SilhouetteShape& b);

// The frames whose poses frame t may take: known (nonzero in `known`, T entries), with a
// shape, more than `exclude_within` frames from t, the `count` most similar first (ties to
// the nearer frame, then the earlier).
std::vector<int> similar_frames(const std::vector<SilhouetteShape>& shapes, const std::vector<uint8_t>& known,
                                int t, int count, int exclude_within = 2);

// `pose` (seen with silhouette `from`) moved to silhouette `to`: the same rotations, the root
// carried in depth by sqrt(from.area / to.area) and across the image by the centroids'
// offset. A pose whose root is not in front of the camera comes back unchanged.
FramePose pose_at_silhouette(const FramePose& pose, const PinholeCamera& camera, const SilhouetteShape& from,
                             const SilhouetteShape& to);

}  // namespace s3o
