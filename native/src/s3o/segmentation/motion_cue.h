// The motion cue: does a pixel move like the subject or like the background?
//
// The background's motion between two frames is one homography (the camera turning, or a
// far scene); the subject's body moves roughly as one affine map. Both are fitted robustly
// (RANSAC) to the optical flow, inside and outside the warped mask, and every pixel's flow
// votes for the nearer one. Where the two motions agree the cue says nothing, so a subject
// the camera follows and a static camera both stay safe.
#pragma once

#include <opencv2/core.hpp>

namespace s3o {

struct MotionCueOptions {
  double noise = 1.0;     // flow error of a pixel that follows its model (pixels)
  double relative = 0.25; // plus this fraction of the two models' disagreement
  double limit = 4.0;     // largest log-odds the cue gives either way
  int grid = 4;           // flow vectors sampled every `grid` pixels for the fits
  // A part of the subject may move unlike the body's affine map (a fast limb): a flow
  // this many pixels (times sigma) from both models counts as subject, not as nearer
  // one. 0 = off (every pixel votes for the nearer model).
  double outlier = 0;
  // The warped mask may hold much background (a drift onto the trees behind a rider):
  // RANSAC may then fit the "subject's" motion to that background, the two models agree
  // and the cue falls silent where it is needed. When the camera moves (the background's
  // median motion over the mask above `camera_motion` pixels) and at least this fraction
  // of the mask's flow strays from the background's homography, the subject's motion is
  // fitted to the strays alone. 0 = off.
  double stray_fraction = 0;
  double camera_motion = 2.0;
};

// Log-odds (CV_32F, frame size; > 0: moves like the subject) from the flow `pull`
// (CV_32FC2, frame t to s) and the warped mask `warped` (CV_8UC1) of frame t. Zero
// everywhere when either region is too small to fit a motion to.
cv::Mat motion_log_odds(const cv::Mat& pull, const cv::Mat& warped, const MotionCueOptions& options);

// How far every pixel's flow `pull` (CV_32FC2) is from the one homography fitted robustly
// to the flow where `background` (CV_8UC1) is set: CV_32F pixels, large where something
// moves against the background. Empty when the background is too small to fit.
cv::Mat background_motion_residual(const cv::Mat& pull, const cv::Mat& background, int grid = 4);

}  // namespace s3o
