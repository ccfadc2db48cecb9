// Binary labelling of an image by a minimum s-t cut (Boykov and Jolly 2001), with GrabCut's
// contrast-sensitive smoothness (Rother et al. 2004): neighbours of similar colour are
// expensive to separate, so the outline follows the image's edges.
#pragma once

#include <opencv2/core.hpp>

namespace s3o {

// Labels of a constraint map (CV_8UC1): free, or fixed to subject or background.
enum CutLabel : uchar { kCutFree = 0, kCutSubject = 1, kCutBackground = 2 };

// `image`: CV_8UC3; `log_odds`: CV_32F of its size, > 0 favours the subject (natural
// logarithms); `fixed`: CV_8UC1 of CutLabel; `smoothness`: GrabCut's gamma, the cost of
// cutting between two neighbours of equal colour (diagonals / sqrt 2), falling off as
// exp(-beta |I_p - I_q|^2) with beta = 1 / (2 <|I_p - I_q|^2>). Returns CV_8UC1 0/255
// (255 = subject). Uses OpenCV's max-flow (cv::detail::GCGraph, the one in cv::grabCut).
cv::Mat graph_cut(const cv::Mat& image, const cv::Mat& log_odds, const cv::Mat& fixed,
                  double smoothness);

// The user's strokes (CV_8UC1 of CutLabel, or empty) laid over `mask` (CV_8UC1 0/255) in
// place: subject strokes set 255, background strokes 0.
void apply_strokes(cv::Mat& mask, const cv::Mat& strokes);

}  // namespace s3o
