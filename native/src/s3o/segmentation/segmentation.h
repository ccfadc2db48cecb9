// Masks from the footage itself (issue 8): the user marks the subject with a box on one
// frame (and optionally foreground/background strokes on any frame); a classical video
// object segmentation gives a mask for every frame.
//
// 1. The marked frame (segmentation/box_segmentation.h): colour models of subject and
//    background and a graph cut, alternated as GrabCut does, seeded by the part of the box
//    least like its surroundings, with motion against the background as a second cue;
//    restarted from several k-means seeds, the result that moves most kept; then carried
//    some frames away and back by step 2, the mask that returns kept instead when it
//    moves more by a margin (a subject split by a post on the marked frame comes back
//    whole once it has passed it).
// 2. Propagation frame by frame in both directions from the marked frame
//    (segmentation/propagation.h): the neighbour's mask warped by the optical flow
//    (flow/flow.h) as a shape prior, local colour models along the outline (after Video
//    SnapCut), the marked frame's colour models, the motion cue, background subtraction
//    when the camera stands still (background_model.h; in step 1 too), a
//    contrast-sensitive graph cut, and a cap on how much the area may change per frame; a
//    subject lost behind an occluder is searched for again around where it was last seen,
//    and the part of a shrinking subject that came out on the far side of an occluder is
//    added (recovery.h).
// 3. A second pass from the far end of the footage: that frame segmented afresh as in step
//    1, in the box of its propagated mask, carried back by step 2; on each frame where the
//    two passes overlap, the mask whose subject moves more is kept (propagation grows a
//    mask badly where the subject shows more of itself, but shrinks one well).
// The defaults are what measured best on DAVIS (see segmentation_davis_test.cc).
//
// Coordinates: continuous pixels, (0, 0) the top-left corner (footage/footage.h). The box
// and strokes are in original pixels; the segmentation works at the working resolution.
#pragma once

#include <cstdint>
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
  // The box around the subject: corners (x0, y0) top-left and (x1, y1) bottom-right, in
  // continuous original pixels (the whole of an 854x480 frame is 0,0,854,480).
  double box_x0 = 0, box_y0 = 0, box_x1 = 0, box_y1 = 0;
  // The frame (0-based) the box is drawn on.
  int box_frame = 0;
  std::vector<MaskStroke> strokes;
  // Long side of the working resolution (as FootageOptions::working_size; 0 = original).
  int working_size = 480;
  FlowOptions flow;

  // The marked frame (box_segmentation.h): "iterated" or "grabcut" (cv::grabCut).
  std::string box_method = "iterated";
  int box_iterations = 5;
  int box_background_components = 8;  // Gaussians of the background's colour model
  double box_seed = 0.4;              // fraction of the box that seeds the subject model
  double box_motion_weight = 0.5;     // weight of motion against the background
  double box_background_weight = 1.0;  // BoxSegmentationOptions::background_weight
  double box_smoothness = 20;         // graph-cut smoothness on the marked frame
  int box_background_bands = 8;      // BoxSegmentationOptions::background_bands
  int box_restarts = 8;              // BoxSegmentationOptions::restarts

  // Propagation (propagation.h): "fusion", "snapcut" or "grabcut".
  std::string method = "fusion";
  double window = 0.4;         // local window radius, fraction of the subject's size
  int colour_components = 5;   // Gaussians of the global colour models
  double colour_weight = 0.8;  // of the local colour log-odds
  double global_weight = 0.3;  // of the marked frame's colour log-odds
  double motion_weight = 0.6;  // of the motion cue (subject's vs background's motion)
  double motion_outlier = 0;   // MotionCueOptions::outlier (0 = off)
  double motion_stray = 0.15;  // MotionCueOptions::stray_fraction (0 = off): under a moving
                               // camera, fit the subject's motion to the mask's flow that
                               // strays from the background's, so a drift onto background
                               // is seen as such
  double shape_gain = 1.0;     // on the calibrated shape prior ("fusion")
  // Weight of background subtraction (background_model.h) when the camera stands still:
  // a pixel far in colour from the frames' median is likelier subject. 0 = off.
  double background_weight = 2.0;
  double smoothness = 2.0;     // graph-cut smoothness (GrabCut's gamma)
  double keyframe_weight = 0.5;  // of the marked frame's colour models against the last frame's
  double window_anchor = 0.3;  // LocalClassifierOptions::anchor: weight of the recent global
                               // subject colour model (the marked frame's mixed with the last
                               // frame's) in every window's subject model, so a part the last
                               // mask lost is not learned as background for good
  double background_ring = 0;  // background colour samples from a ring this wide (fraction
                               // of the subject's size) around it; 0 = the whole frame
  double reach = 0.3;          // pieces farther than this (fraction of the size) from the
                               // largest are dropped; 0 = keep all
  double min_piece = 0.02;     // new pieces (not on the warped mask) of at least this
                               // fraction of the area are kept, smaller ones dropped
  double max_area_change = 0.25;  // largest area change against the warped mask; 0 = no cap
  double band = 0.25;          // "grabcut": uncertain band, fraction of the size
  double sigma_min = 2;        // "snapcut": shape-prior width where colour fails (pixels)
  double confidence_cutoff = 0.85;  // "snapcut": colour confidence below which shape rules
  bool flow_consistency = false;    // "snapcut": distrust the shape where the flow fails its
                                    // forward-backward check (costs the reverse flow)
  // Recovery after loss (recovery.h): when the area falls below `lost_fraction` of its
  // largest over the last 8 frames, or the area cap kept the warped mask two frames
  // running, the subject counts as lost, and every frame until it is found again is
  // searched around where it was last seen (moved on at its last speed, grown by
  // `recover_search` of its size and 4 pixels a frame) with the marked frame's colour
  // models and the motion cue.
  bool recover = true;
  double lost_fraction = 0.7;
  double recover_search = 1.0;
  double recover_motion_weight = 2.0;  // RedetectOptions::motion_weight
  double recover_bias = -1.0;          // RedetectOptions::bias
  // Parts seen again beside an occluder (recovery.h emerged_parts): when the area is below
  // `emerge_below` of its largest over the last 8 frames (or before the subject was lost),
  // pieces of the search that lie within `emerge_reach` of the subject's size from the
  // mask and whose mean log-odds reach `emerge_evidence` join the mask (libby's dog
  // walking behind a trunk or a post). emerge_evidence 0 = off.
  double emerge_evidence = 4.5;
  double emerge_reach = 0.7;
  double emerge_below = 0.9;
  // The marked frame's mask checked by a round trip (segmentation.cc round_trip): carried
  // this many frames away and back, the returned mask kept in its place when it overlaps
  // it by `round_trip_overlap` (IoU) and its subject moves more against the rest of the
  // box by `round_trip_margin` (box_segmentation.h motion_contrast). 0 = off. The second
  // pass's fresh mask is checked the same way.
  int round_trip = 15;
  double round_trip_overlap = 0.5;
  // Legs planted on the ground move as the background does, so a mask that lost them
  // stands out a little more in motion: a returned mask must stand out by this much more
  // (dog's second pass: the fresh mask of frame 59 that kept its hind legs lost by a hair;
  // with the margin it stays, and the other DAVIS clips' masks are unchanged:
  // docs/BENCHMARKS.md, segmentation).
  double round_trip_margin = 0.05;
  // A second pass from the far end of the footage (segmentation.cc second_pass): that
  // frame segmented afresh in the box of its propagated mask grown by `second_pass_grow`
  // of its size each side, carried back to the marked frame, and on each frame where the
  // two overlap by `second_pass_overlap` (IoU), its mask kept when its subject moves more
  // against the rest of their box by `second_pass_margin` (box_segmentation.h
  // motion_contrast).
  bool second_pass = true;
  double second_pass_grow = 0.2;
  double second_pass_overlap = 0.5;
  double second_pass_margin = 0.1;
  uint64_t seed = 0;  // of the k-means in every colour model

  // Throws InputError naming the setting: a box that covers nothing (zero area or
  // inverted), a negative frame index, an empty stroke, knobs out of range.
  void Check() const;
  // Check() and the checks that need the footage: a box outside the frame, a box or stroke
  // on a frame index that does not exist, strokes outside the frame.
  void CheckAgainst(cv::Size original_size, int num_frames) const;
};

// The options of the box (x0, y0, x1, y1), in original pixels, drawn on `box_frame`, at
// the working size and with the optical flow of the phases; the rest default. Checked
// (InputError naming the problem), a box that is not four numbers included.
SegmentationOptions box_segmentation_options(const std::vector<double>& box, int box_frame,
                                             int working_size, const FlowOptions& flow);

// Masks of every frame. `frames`: T x CV_8UC3 (BGR) at the working resolution of footage
// whose original frames are `original_size` (scale = frames[0].cols / original_size.width).
// Returns T x CV_8UC1 masks (0/255) at the working resolution. Reports phase "masks" and
// checks cancel at least twice a second.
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

// A working-resolution mask brought to `original_size` (CV_8UC1, 0/255): bilinear, then
// thresholded at one half, so the outline is smooth rather than blocky.
cv::Mat mask_to_original(const cv::Mat& working_mask, cv::Size original_size);

struct MaskResult {
  cv::Size original_size, working_size;
  double scale = 1.0;                    // working = original * scale
  std::vector<std::string> frame_names;  // of the footage, in order
  std::vector<cv::Mat> masks;            // T x CV_8UC1 (0/255), original size
  std::vector<cv::Mat> working_masks;    // T x CV_8UC1 (0/255), working size
  double seconds = 0;                    // wall time
};

// The entry point: reads `footage_path` (a video or a frame folder, as load_footage does),
// checks the options against it and segments every frame.
MaskResult make_masks(const std::string& footage_path, const SegmentationOptions& options,
                      const Progress& progress = {});

// Writes masks as `%05d.png` (0/255) into `folder` atomically (core/files.h AtomicFolder):
// the folder appears whole or not at all, and a folder S3O did not write is never replaced
// (InputError). The folder then serves as `--masks`. A non-empty `record` (text, such as
// the settings as JSON) goes into the hidden file `.masks.json`, which mask readers skip.
void write_mask_folder(const std::string& folder, const std::vector<cv::Mat>& masks,
                       const std::string& record = "");

// The settings that change the masks, as text for a cache key (beside footage_fingerprint).
std::string segmentation_fingerprint(const SegmentationOptions& options);

}  // namespace s3o
