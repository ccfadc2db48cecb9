// Debug pictures of a posed model for the bundle's debug/ folder.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "s3o/pipeline/model.h"

namespace s3o {

// Frame t (CV_8UC3, working size) with the posed mesh of the model as a tinted silhouette
// and its outline, the mask's outline in green, the bones as lines between their posed
// heads and tails, and a caption (e.g. the frame's IoU).
cv::Mat draw_model_overlay(const ArticulatedModel& model, int t, const cv::Mat& frame,
                           const cv::Mat& mask, const std::string& caption = "");

// Silhouette IoU of the posed model against the mask of frame t (both working size).
double silhouette_iou(const ArticulatedModel& model, int t, const cv::Mat& mask);

}  // namespace s3o
