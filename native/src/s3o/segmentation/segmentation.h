// Masks from the footage itself (issue 8): the user marks the subject with a box on one
// frame (and optionally foreground/background strokes on any frame); a classical video
// object segmentation gives a mask for every frame.
//
// On the marked frame GrabCut (Rother et al. 2004) separates the subject inside the box
// from the background, learning a colour model of each. The mask is then carried frame by
// frame in both directions from the marked frame: the previous mask, warped by the optical
// flow (flow/flow.h), is a strong shape prior; colour models learned on the marked frame
// and updated on the previous one say what is subject; a graph cut balances both with
// contrast-sensitive smoothness; and the area may change by only so much per frame.
//
// Coordinates: continuous pixels, (0, 0) the top-left corner (footage/footage.h). The box
// and strokes are in original pixels; segment_video works at the working resolution.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "s3o/core/progress.h"
#include "s3o/flow/flow.h"

namespace s3o {

// A brush stroke the user draws to correct the masks: every pixel within `radius` of the
// polyline through `points` is subject (foreground) or not (background) on `frame`.
struct MaskStroke {
  int frame = 0;
  std::vector<cv::Point2d> points;  // original pixels, at least one
  bool foreground = true;
  double radius = 5;  // original pixels
};

struct SegmentationOptions {
  // The box around the subject, corners (x0, y0) top-left and (x1, y1) bottom-right in
  // continuous original pixels (a box of the whole 854x480 frame is 0,0,854,480).
  double box_x0 = 0, box_y0 = 0, box_x1 = 0, box_y1 = 0;
  // The frame (0-based) the box is drawn on.
  int box_frame = 0;
  std::vector<MaskStroke> strokes;
  // Long side of the working resolution (as FootageOptions::working_size; 0 = original).
  int working_size = 480;
  FlowOptions flow;

  // Method knobs (defaults are what measured best on DAVIS, see the report in the tests).
  // "graphcut": a graph cut with colour, shape-prior and smoothness terms per frame;
  // "grabcut": cv::grabCut per frame seeded by the warped mask's eroded interior and
  // dilated exterior (the baseline).
  std::string method = "graphcut";
  int grabcut_iterations = 5;  // on the marked frame
  // The marked frame: "grabcut" (cv::grabCut in the box) or "iterated" (the same iteration
  // with our colour models, more background Gaussians and the motion cue).
  std::string box_method = "grabcut";
  int box_background_components = 8;
  double box_motion_weight = 1.0;
  double box_smoothness = 50;
  double box_colour_limit = 30;
  // The first subject model comes from this fraction of the box least like the background
  // ("iterated"; 0 = the whole box, as GrabCut).
  double box_seed = 0.5;
  // 0: motion against the background's homography (one-sided); 1: subject vs background motion.
  int box_motion_mode = 0;
  int colour_components = 5;   // Gaussians per colour model
  // Width of the uncertain band around the warped mask, as a fraction of the subject's
  // size (square root of its area); outside it the warped mask's label is kept.
  double band = 0.25;
  // Softness of the shape prior, as a fraction of the subject's size: the prior's log-odds
  // are the signed distance to the warped outline divided by this.
  double shape_softness = 0.03;
  // Weight of the colour log-odds against the shape prior.
  double colour_weight = 1.0;
  // Contrast-sensitive smoothness (GrabCut's gamma).
  double smoothness = 50;
  // Weight of the colour model of the marked frame against the previous frame's.
  double keyframe_weight = 0.5;
  // Background colour samples come from a ring this wide around the subject (fraction of
  // its size); 0 = the whole frame.
  double background_ring = 0.0;
  // The mask's area may grow or shrink by at most this fraction per frame.
  double max_area_change = 0.25;
  // Also compute the reverse flow and trust the shape prior less where the two disagree.
  bool flow_consistency = false;
  // Local classifiers (method "snapcut"): window radius as a fraction of the subject's
  // size, the shape prior's width where colour does not separate (working pixels), and the
  // colour confidence below which the shape rules.
  double window = 0.25;
  double sigma_min = 2;
  double confidence_cutoff = 0.85;
  // Pieces of the mask farther than this (fraction of the subject's size) from its largest
  // piece are dropped; 0 = keep all.
  double reach = 0.3;
  // New pieces (not on the warped mask) are kept when at least this fraction of its area;
  // so a part seen again beside an occluder comes back, specks do not.
  double min_piece = 0.02;
  // Gain on the calibrated shape prior (method "fusion").
  double shape_gain = 1;
  // Previous-frame labels whose colour the marked frame's models call the other class by
  // more than these log-odds do not train the local models; 0 = all do.
  double trust = 0;
  // Weight of the marked frame's global colour models beside the local ones ("snapcut").
  double global_weight = 0;
  // Weight of the motion cue (segmentation/motion_cue.h) in the graph cut; 0 = off.
  double motion_weight = 0;
  // 0: one-sided (moving against the background's homography); 1: subject vs background.
  int motion_mode = 1;
  // Scale the motion weight each frame by how well the cue agrees with the warped mask.
  bool motion_adaptive = false;
  // Seed of the k-means inside GrabCut and the colour models.
  uint64_t seed = 0;

  // Throws InputError naming the setting: a box that covers nothing (zero area or
  // inverted), a negative frame index, an empty stroke, knobs out of range.
  void Check() const;
  // The checks that need the footage: a box outside the frame, a box or stroke on a frame
  // index that does not exist, strokes outside the frame. `original_size` in pixels.
  void CheckAgainst(cv::Size original_size, int num_frames) const;
};

// Masks of every frame. `frames`: T x CV_8UC3 (BGR) at the working resolution, the
// footage's original frames being `original_size` (so scale = frames[0].cols /
// original_size.width). Returns T x CV_8UC1 masks (0/255) at the working resolution.
// Reports phase "masks" and checks cancel at least twice a second.
std::vector<cv::Mat> segment_video(const std::vector<cv::Mat>& frames, cv::Size original_size,
                                   const SegmentationOptions& options,
                                   const Progress& progress = {});

// The masks of every frame from one mask `key_mask` (CV_8UC1, working size, nonzero =
// subject) of frame `key_frame`, carried both ways as segment_video does (the box is not
// used; the strokes are). Returns T x CV_8UC1 (0/255) at the working resolution.
std::vector<cv::Mat> propagate_masks(const std::vector<cv::Mat>& frames, cv::Size original_size,
                                     int key_frame, const cv::Mat& key_mask,
                                     const SegmentationOptions& options,
                                     const Progress& progress = {});

// A working-resolution mask brought to `original_size` (CV_8UC1, 0/255), with its outline
// smoothed rather than blocky.
cv::Mat mask_to_original(const cv::Mat& working_mask, cv::Size original_size);

struct MaskResult {
  cv::Size original_size, working_size;
  double scale = 1.0;                    // working = original * scale
  std::vector<std::string> frame_names;  // of the footage, in order
  std::vector<cv::Mat> masks;            // T x CV_8UC1 (0/255), original size
  std::vector<cv::Mat> working_masks;    // T x CV_8UC1 (0/255), working size
  double seconds = 0;                    // wall time
};

// The entry point: reads `footage_path` (a video or a frame folder), checks the options
// against it and segments every frame.
MaskResult make_masks(const std::string& footage_path, const SegmentationOptions& options,
                      const Progress& progress = {});

// Writes masks as `%05d.png` (0/255) into `folder` atomically (core/files.h AtomicFolder):
// the folder appears whole or not at all. InputError for a folder S3O did not write.
void write_mask_folder(const std::string& folder, const std::vector<cv::Mat>& masks);

// The settings that change the masks, as text for cache keys (with footage_fingerprint).
std::string segmentation_fingerprint(const SegmentationOptions& options);

}  // namespace s3o
