// Finding the subject again after propagation lost it (an occluder passed in front, the
// area collapsed, or the area cap kept a warped mask the evidence no longer sees): frame-by-
// frame propagation only looks near the warped mask, so a subject that comes out from
// behind a tree elsewhere is never seen again. Re-detection searches a region around where
// the subject was last seen with the marked frame's colour models and the motion cue (what
// moves against the background's homography), cuts it with the contrast-sensitive graph
// cut and takes the piece with the most evidence, if its area is plausible and its evidence
// beats the propagated mask's (so a mask that is right, only smaller, stays).
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "s3o/segmentation/colour_model.h"

namespace s3o {

struct RedetectOptions {
  double colour_weight = 1.0;   // of the marked frame's colour log-odds
  double colour_limit = 4.0;    // colour log-odds beyond this say nothing more
  double motion_weight = 1.5;   // of the motion against the background (one-sided)
  double bias = 0.0;            // added to every pixel's log-odds (< 0: more background)
  double smoothness = 2.0;      // graph-cut smoothness
  double min_area = 0.25;       // the piece must hold at least this of `reference_area`
  double max_area = 2.0;        // and at most this
  // The found piece replaces the propagated mask only when its mean log-odds beat the
  // mask's by this much (the mask may be right, only smaller: the subject half hidden).
  double margin = 0.5;
};

// The subject found again on `image` (CV_8UC3): `pull` the flow from it to its neighbour
// (CV_32FC2); `mask` (CV_8UC1) the propagated mask (its pieces that touch the found piece
// are kept with it; it is left out of the background's motion fit); `key` the marked
// frame's colour models; `reference_area` the subject's area (pixels) before it was lost.
// `region`: where to search (empty = the whole frame). Returns CV_8UC1 0/255, empty when
// no piece is plausible.
cv::Mat redetect_subject(const cv::Mat& image, const cv::Mat& pull, const cv::Mat& mask,
                         const ColourModels& key, double reference_area,
                         const RedetectOptions& options, const cv::Rect& region = cv::Rect());

// Parts of the subject seen again beside an occluder: a subject that walks behind a post
// or a trunk keeps, frame by frame, only the part that has not gone behind it yet (the
// warped mask cannot cross the occluder), while the part that went first comes out on the
// far side, beyond the reach of propagation; redetect_subject keeps the mask (the part
// left has the surer mean evidence). The region is cut as redetect_subject does; the
// pieces at most a tenth on `mask`, within `reach` of it, of at least `min_area` of
// `reference_area`, whose mean log-odds reach `min_evidence`, are returned (CV_8UC1 0/255,
// no pixel set when none), in raster order while `mask` and they stay within `max_area`
// times `reference_area`.
struct EmergedOptions {
  double min_evidence = 4.5;  // mean log-odds of a piece (the colours alone give at most 4)
  double reach = 0.7;         // from the mask, times sqrt(reference_area) pixels
  double min_area = 0.05;     // of reference_area
  double max_area = 1.2;      // mask and pieces together, of reference_area
};
cv::Mat emerged_parts(const cv::Mat& image, const cv::Mat& pull, const cv::Mat& mask,
                      const ColourModels& key, double reference_area,
                      const RedetectOptions& redetect, const EmergedOptions& options,
                      const cv::Rect& region = cv::Rect());

// Tracks whether the subject is lost: its area fell below `collapse` times the largest
// area of the last `window` frames. Then the reference area stays that largest one until
// a re-detection succeeds.
class LossTracker {
 public:
  LossTracker(double collapse = 0.5, int window = 8) : collapse_(collapse), window_(window) {}
  // Area of the frame just made; returns true when the subject counts as lost now.
  bool update(double area);
  // The subject was found again with this area.
  void found(double area);
  double reference_area() const { return reference_; }
  bool lost() const { return lost_; }

 private:
  double collapse_;
  int window_;
  std::vector<double> recent_;
  bool lost_ = false;
  double reference_ = 0;
};

}  // namespace s3o
