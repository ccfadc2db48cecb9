// Background subtraction for footage from a camera that stands still: the background is
// then one image, the per-pixel median of the frames (the subject moves on, so each pixel
// shows the background in most of them), and a pixel far in colour from it is likely
// subject. On DAVIS breakdance this sees the dancer's dark trousers against the dark
// crowd, where the colour models cannot tell them apart and the flow of the fast legs fails.
// Under a moving camera the median means nothing: still_background returns no image and
// the cue is off.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "s3o/core/progress.h"
#include "s3o/flow/flow.h"

namespace s3o {

struct BackgroundModelOptions {
  // The camera stands still when, between the first, middle and last frames, the median
  // optical flow over the frame stays under this many pixels (working resolution).
  double still_motion = 1.0;
  int samples = 31;  // frames (evenly spread) the median is taken over
};

// The background of footage from a still camera.
struct BackgroundModel {
  cv::Mat image;   // CV_8UC3: the per-pixel median of the frames
  cv::Mat lab;     // CV_32FC3: `image` in CIELAB, made once for every frame's cue
  cv::Mat spread;  // CV_32F: per pixel, the median CIELAB distance of the frames from it
                   // (a crowd that sways, leaves in the wind: large; a wall: small)
  bool empty() const { return image.empty(); }
};

// The background of `frames` (T x CV_8UC3, one size) when the camera stands still, else
// empty. Empty too for fewer than 3 frames, too few for a median to see past the subject.
// Checks cancel.
BackgroundModel still_background(const std::vector<cv::Mat>& frames, const FlowOptions& flow,
                                 const BackgroundModelOptions& options, const Progress& progress = {});

// Log-odds (CV_32F of `roi`'s size; > 0: subject) that each pixel of `image` (CV_8UC3, the
// model's size) in `roi` differs from the background: the CIELAB distance less the pixel's
// noise, in units of that noise, clamped to [-1, 4]. The noise: twice the pixel's spread,
// and at least twice the median distance over the whole frame (light changing) and 2.
// Far from the background says subject; near it says background only weakly, since a
// subject may wear the background's colours.
cv::Mat background_log_odds(const cv::Mat& image, const BackgroundModel& background, const cv::Rect& roi);

// Whether the model sees the subject the user marked: at least `fraction` of the pixels
// of `box` on `image` (its frame) stand out from the background (log-odds > 0). A subject
// that moves little over the footage is itself in the median, and the cue would call it
// background (tests/native's five-frame disc; BackgroundModel.ASubjectThatStaysIsNotSeen).
bool sees_subject(const BackgroundModel& background, const cv::Mat& image, const cv::Rect& box,
                  double fraction = 0.2);

}  // namespace s3o
