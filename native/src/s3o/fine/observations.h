// The observations the fits compare the model with, prepared once per phase: each frame's
// mask with its distance field (render/distance_field.h), and each pair of consecutive
// frames' optical flow with the forward-backward reliability masks (flow/flow.h).
//
// A frame whose mask is empty or tiny (below min_mask_fraction of the image) carries no
// silhouette: `usable` is false and the fits leave its silhouette terms out (its motion
// then follows the flow and the smoothness of its neighbours), so a degenerate frame never
// divides by an empty area.
#pragma once

#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "s3o/flow/flow.h"
#include "s3o/footage/footage.h"
#include "s3o/render/distance_field.h"

namespace s3o {

struct FrameObservation {
  cv::Mat mask;                                // CV_8UC1, 0 / 255, working size
  std::shared_ptr<const DistanceField> field;  // of the mask; null when not usable
  bool usable = false;                         // the mask is large enough to fit to
  int area = 0;                                // foreground pixels
  // energies/texture.h's image of the frame (CV_32FC3), or null when not asked for.
  std::shared_ptr<const cv::Mat> texture;
};

// Flow between frames t and t + 1 (shared, not copied: cv::Mat headers).
struct PairObservation {
  std::shared_ptr<const cv::Mat> forward;   // CV_32FC2, t -> t + 1
  std::shared_ptr<const cv::Mat> backward;  // CV_32FC2, t + 1 -> t
  cv::Mat forward_valid, backward_valid;    // CV_8UC1, nonzero = reliable
  bool usable() const { return forward && backward && !forward->empty() && !backward->empty(); }
};

struct Observations {
  cv::Size size;                          // working resolution
  std::vector<FrameObservation> frames;   // T
  std::vector<PairObservation> pairs;     // T - 1, or empty without flow

  int num_frames() const { return static_cast<int>(frames.size()); }
  bool has_flow(int t) const {
    return t >= 0 && t < static_cast<int>(pairs.size()) && pairs[t].usable();
  }
};

// One frame's observation from its mask (CV_8UC1, nonzero = foreground).
FrameObservation observe_mask(const cv::Mat& mask, double min_mask_fraction = 1e-4);

// The observations of footage (masks) and flow (T - 1 pairs, or empty for none), with
// each frame's texture image when `texture` (kTextureBlur pixels of blur). Distance
// fields are built in parallel (OpenCV's threads). Throws InputError when the flow does
// not match the footage (count, size or type).
Observations make_observations(const Footage& footage, const Flow& flow,
                               double min_mask_fraction = 1e-4, bool texture = false);

// The texture images' blur at the working resolution: enough for the slope to reach a
// limb's width, little enough to keep a sleeve apart from the shirt.
constexpr double kTextureBlur = 2.0;

}  // namespace s3o
