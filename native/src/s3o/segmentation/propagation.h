// One step of mask propagation: the mask of frame t from the mask of its neighbour s
// (nearer the marked frame) and the optical flow from t to s.
//
// The previous mask is warped by the flow; windows along the warped outline learn local
// colour models on frame s (segmentation/local_classifiers.h); and a graph cut
// (segmentation/graph_cut.h) labels the pixels the windows cover, every other pixel
// keeping its warped label. Methods:
// - "fusion" (default): the cut's log-odds are a sum of calibrated evidence: a shape prior
//   that saturates with the distance to the warped outline (so strong colour evidence can
//   win back a part the warp lost, such as one seen again beside an occluder), the local
//   colour log-odds, the marked frame's global colour log-odds and the motion cue
//   (segmentation/motion_cue.h).
// - "snapcut": Video SnapCut's mix of shape and colour by the colour confidence of each
//   window (Bai et al. 2009).
// - "grabcut": cv::grabCut seeded by the warped mask (its interior deeper than the band
//   fixed to subject, its exterior farther than the band to background).
// Then pieces far from the main body are dropped, small holes filled, the strokes obeyed,
// and the area may change by at most max_area_change against the warped mask (else the cut
// is redone leaning twice as hard on the shape, and finally the warped mask is kept).
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "s3o/segmentation/background_model.h"
#include "s3o/segmentation/colour_model.h"
#include "s3o/segmentation/segmentation.h"

namespace s3o {

struct PropagationInput {
  cv::Mat previous_image, previous_mask;  // frame s: CV_8UC3, CV_8UC1 0/255
  cv::Mat image;                          // frame t: CV_8UC3
  cv::Mat pull;                           // CV_32FC2 flow from t to s
  cv::Mat valid;                          // CV_8UC1 consistency of `pull`, or empty
  cv::Mat strokes;                        // CV_8UC1 CutLabel of frame t, or empty
  ColourModels running;                   // colour models of the recent frames
  ColourModels key;                       // colour models of the marked frame
  BackgroundModel background;  // the still camera's background (background_model.h), or empty
};

// The mask of frame t, CV_8UC1 0/255. `kept_warped` (if given) says whether the area cap
// rejected the cuts and the warped mask was kept: the evidence no longer sees the subject
// where the shape says it is.
cv::Mat propagate_step(const PropagationInput& in, const SegmentationOptions& options, uint64_t seed,
                       bool* kept_warped = nullptr);

}  // namespace s3o
