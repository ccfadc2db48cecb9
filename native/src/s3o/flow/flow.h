// Optical flow between consecutive frames, forward and backward, with a
// forward-backward consistency mask marking occluded or unreliable pixels.
//
// Convention (OpenCV's): forward[t] at pixel p of frame t is the displacement d such that
// p + d is the same surface point in frame t + 1; backward[t] maps frame t + 1 to t.
// x is to the right and y down. A synthetic shift to the right gives positive x.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "s3o/core/progress.h"

namespace s3o {

struct FlowOptions {
  // "dis" (OpenCV DIS), "farneback", "deepflow", "pcaflow" or "tvl1".
  std::string method = "dis";
  // DIS preset: "ultrafast", "fast" or "medium".
  std::string dis_preset = "medium";
  // Forward-backward check (Sundaram et al. 2010): a pixel is consistent when
  // |f + b(p + f)|^2 <= alpha (|f|^2 + |b(p + f)|^2) + beta.
  double fb_alpha = 0.01;
  double fb_beta = 0.5;

  void Check() const;
};

struct Flow {
  std::vector<cv::Mat> forward;         // T-1 x CV_32FC2, frame t -> t+1
  std::vector<cv::Mat> backward;        // T-1 x CV_32FC2, frame t+1 -> t
  std::vector<cv::Mat> forward_valid;   // T-1 x CV_8UC1, 255 where forward is consistent
  std::vector<cv::Mat> backward_valid;  // T-1 x CV_8UC1, 255 where backward is consistent
};

// Flow from `from` to `to` (both CV_8UC3 BGR of one size) with the chosen method.
cv::Mat compute_flow(const cv::Mat& from, const cv::Mat& to, const FlowOptions& options);

// 255 where `flow` (a -> b) and `back` (b -> a) agree at p and p + flow(p).
cv::Mat consistency_mask(const cv::Mat& flow, const cv::Mat& back, const FlowOptions& options);

// Warps an image of frame t + 1 back onto frame t through forward[t] (bilinear):
// result(p) = image(p + flow(p)).
cv::Mat warp_backward(const cv::Mat& image, const cv::Mat& flow);

// Forward and backward flow between every pair of consecutive frames, spread over the
// threads OpenCV is allowed (cv::setNumThreads).
Flow compute_video_flow(const std::vector<cv::Mat>& frames, const FlowOptions& options,
                        const Progress& progress = {});

}  // namespace s3o

namespace s3o {

// A picture of a flow field for people: hue = direction, saturation = speed relative to
// `max_speed` (<= 0: the field's own largest speed), black where `valid` is 0 (if given).
cv::Mat flow_to_color(const cv::Mat& flow, const cv::Mat& valid = cv::Mat(), double max_speed = 0);

}  // namespace s3o
