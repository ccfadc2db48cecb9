// Debug pictures of the skeleton update for the bundle's debug/ folder: the posed skeleton
// over a frame, and the posed mesh coloured by each vertex's strongest bone (the paper's
// Figure 7, "the vertex in the color of the bone which has the maximum skinning weight").
#pragma once

#include <opencv2/core.hpp>

#include "s3o/pipeline/model.h"

namespace s3o {

// A distinct colour (BGR) for bone b, the same in every picture.
cv::Scalar bone_color(int b);

// The bones of frame t projected over `frame` (CV_8UC3 of the camera's size; empty: a
// black picture), a line per bone in its colour and a dot per joint. Returns CV_8UC3.
// Throws InputError for a frame out of range or a picture of another size.
cv::Mat draw_skeleton(const cv::Mat& frame, const ArticulatedModel& model, int t);

// The posed mesh of frame t ray-cast over `frame`, every pixel in the colour of the
// strongest bone of the nearest vertex of the face it sees, blended by `alpha`, with the
// skeleton drawn thin on top. Returns CV_8UC3.
cv::Mat draw_bone_regions(const cv::Mat& frame, const ArticulatedModel& model, int t,
                          double alpha = 0.7);

}  // namespace s3o
