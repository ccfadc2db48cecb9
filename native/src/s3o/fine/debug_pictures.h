// Debug pictures of a fitted model (issue 5: "reprojected mesh over chosen frames" in the
// bundle's debug/ folder): the posed mesh's silhouette tinted over the frame with its
// outline, the mask's outline, and the skeleton's bones (head to tail) on top.
#pragma once

#include <opencv2/core.hpp>

#include "s3o/pipeline/model.h"

namespace s3o {

// frame: CV_8UC3 at the model's working resolution (model.camera); mask: CV_8UC1 of the
// same size or empty. Returns CV_8UC3. Throws InputError for a frame of another size or
// type, or t out of range.
cv::Mat draw_model_overlay(const cv::Mat& frame, const cv::Mat& mask, const ArticulatedModel& model, int t);

}  // namespace s3o
