// The subject on the marked frame, from the user's box (and strokes).
//
// "grabcut": cv::grabCut initialised with the box (Rother et al. 2004).
// "iterated" (the default, it measured better on DAVIS): the same alternation of colour
// models and graph cut, but (1) the first subject model comes from the part of the box
// least like the background around it, in colour and in motion against the background,
// since a loose box holds much background that GrabCut would otherwise keep; (2) more
// Gaussians for the background, which is the more varied; (3) the motion cue: what moves
// against the background's homography (to the neighbour frame) is likelier subject;
// (4) a second run whose background model also knows each band of rows beside the box
// (the horizon's trees behind a rider), kept when it takes out part, not most, of the first;
// (5) restarts from other k-means seeds, the one whose subject moves most against the rest
// of the box kept, since the alternation has more than one local minimum.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "s3o/core/progress.h"
#include "s3o/segmentation/background_model.h"
#include "s3o/flow/flow.h"

namespace s3o {

struct BoxSegmentationOptions {
  std::string method = "iterated";  // "iterated" or "grabcut"
  int iterations = 5;
  int subject_components = 5;        // Gaussians of the subject's colour model
  int background_components = 8;     // and of the background's ("iterated")
  double seed_fraction = 0.4;        // of the box that seeds the subject model; 0 = all
  double motion_weight = 0.5;        // of the motion cue ("iterated"); 0 = off
  double background_weight = 1.0;    // of background subtraction ("iterated", when segment_box
                                     // is given a background); 0 = off
  double smoothness = 20;            // graph-cut smoothness ("iterated"; GrabCut's is 50)
  int background_bands = 8;          // bands of rows beside the box with a background model
                                     // of their own ("iterated"); 0 or 1 = off
  double background_drop_min = 0.05;  // the banded result is kept when it is smaller than
  double background_drop_max = 0.25;  // the plain one by this much, and not by more than this
  int restarts = 8;                  // runs from different k-means seeds ("iterated", with
                                     // the motion cue); most_moving picks one
  FlowOptions flow;
  uint64_t seed = 0;
};

// `frames`: T x CV_8UC3; `frame`: the marked one; `box`: working pixels inside the frame;
// `strokes`: empty or CV_8UC1 of CutLabel (graph_cut.h) for this frame; `background`: the
// still camera's background (background_model.h) or empty. Returns CV_8UC1 0/255: the
// largest piece with small holes filled, the strokes obeyed.
cv::Mat segment_box(const std::vector<cv::Mat>& frames, int frame, const cv::Rect& box,
                    const cv::Mat& strokes, const BoxSegmentationOptions& options,
                    const Progress& progress = {}, const BackgroundModel& background = {});

// The motion cue segment_box judges its runs by: per pixel of frame `frame` (CV_32F, the
// frame's size), how much it moves against the background's homography to the neighbour
// frame, fitted around `box`, in units of the background's own residual, clamped to
// [-2, 4]. Empty when the motion weight is 0, the footage has one frame or the
// background's motion cannot be fitted.
cv::Mat box_motion(const std::vector<cv::Mat>& frames, int frame, const cv::Rect& box,
                   const BoxSegmentationOptions& options, const Progress& progress = {});

// How much more the subject `mask` (CV_8UC1, nonzero = subject) moves than the rest of
// `box`: the mean of `motion` (CV_32F, the motion cue, > 0 moving against the background)
// over the mask's pixels in the box less its mean over the box's other pixels (a side
// with no pixels counts 0).
double motion_contrast(const cv::Mat& motion, const cv::Mat& mask, const cv::Rect& box);

// The index of the mask of `masks` (at least one) of the largest motion_contrast, the first
// of equals; 0 when `motion` is empty.
size_t most_moving(const std::vector<cv::Mat>& masks, const cv::Mat& motion, const cv::Rect& box);

}  // namespace s3o
