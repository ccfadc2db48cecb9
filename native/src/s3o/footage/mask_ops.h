// Small operations on binary masks (CV_8UC1, nonzero = subject), shared by footage (cleaning
// the given masks) and segmentation (making them).
#pragma once

#include <opencv2/core.hpp>

namespace s3o {

// Signed distance to the outline of `mask` in pixels: positive inside, negative outside,
// the outline (between an inside and an outside pixel) at 0. CV_32F.
cv::Mat signed_distance(const cv::Mat& mask);

// Keeps the largest 8-connected piece of `mask` and the pieces within `reach` pixels of
// it: the subject is one body, perhaps cut into nearby pieces by an occluder, so far-away
// pieces are flow outliers or stray matches that would otherwise live on. In place, 0/255.
void keep_near_largest(cv::Mat& mask, double reach);

// Keeps the largest piece, the pieces of which at least a tenth lies on `prior` (if given)
// and the pieces of at least `min_piece` pixels; fills holes of at most `max_hole` pixels.
// In place, 0/255.
void keep_pieces(cv::Mat& mask, const cv::Mat& prior, double min_piece, double max_hole);

// `mask` eroded by a disc of radius r, or `mask` itself when that would leave less than a
// quarter of it (a thin subject would vanish).
cv::Mat eroded(const cv::Mat& mask, int r);

// `mask` dilated by a disc of radius r.
cv::Mat dilated(const cv::Mat& mask, int r);

}  // namespace s3o
