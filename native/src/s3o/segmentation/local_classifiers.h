// Localized classifiers along the subject's outline, after Video SnapCut (Bai et al.,
// SIGGRAPH 2009): overlapping windows on the warped outline each learn colour models of
// subject and background on the previous frame, say how well those models separate the two
// there (colour confidence), and mix colour with the warped shape accordingly: where colour
// separates well the shape prior is loose, where it does not the warped shape rules.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "s3o/segmentation/colour_model.h"

namespace s3o {

struct LocalClassifierOptions {
  int radius = 20;            // windows are (2 radius) x (2 radius) pixels
  double spacing = 1.0;       // distance between window centres along the outline, in radii
  int components = 3;         // Gaussians per local colour model
  double sigma_min = 2;       // shape-prior width where colour does not separate (pixels)
  double confidence_cutoff = 0.85;  // colour confidence below which the shape rules
  int min_samples = 20;       // fewer pixels of one class in a window: use the global model
  // Mix shape and colour by the colour confidence (SnapCut's probability); off, the
  // probability is the colour's alone and the confidence is not computed (quicker).
  bool mix_shape = true;
  // Each window's subject model is learned on the previous frame's mask, so a part the
  // mask lost (a shaded leg) is learned as background there and stays lost, frame after
  // frame. The subject's likelihood is mixed with this weight of the global subject model
  // (`global_foreground`): a colour of the subject as a whole is not called background
  // only because the last mask missed it. 0 = the window's model alone.
  double anchor = 0;
};

struct LocalProbability {
  cv::Mat probability;  // CV_32F, P(subject) per pixel of the frame (the warped mask where uncovered)
  cv::Mat covered;      // CV_8UC1, 255 where some window covers the pixel
  cv::Mat colour;       // CV_32F, the windows' colour log-odds alone (0 where uncovered)
  int windows = 0;
};

// `previous`, `previous_mask`: frame s (CV_8UC3) and its mask (CV_8UC1 0/255);
// `image`, `warped`: frame t and the previous mask warped onto it; `pull`: the flow from
// t to s (CV_32FC2); `global_*`: colour models used where a window lacks samples of a class;
// `reliable` (CV_8UC1 or empty): where it is 0 the flow failed its consistency check, so
// the warped shape says nothing there and colour decides.
LocalProbability local_probability(const cv::Mat& previous, const cv::Mat& previous_mask,
                                   const cv::Mat& image, const cv::Mat& warped, const cv::Mat& pull,
                                   const ColourModel& global_foreground,
                                   const ColourModel& global_background,
                                   const LocalClassifierOptions& options, uint64_t seed,
                                   const cv::Mat& reliable = cv::Mat());

}  // namespace s3o
