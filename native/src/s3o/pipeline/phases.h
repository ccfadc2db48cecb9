// The phases as functions (paper Algorithm 1): each runs what it needs of the phases
// before it (reusing their cached results), writes the bundle of its result into `out`,
// and leaves its own result in the cache for the phases after it.
//
//   run_coarse:  preprocess -> coarse shape (2D skeletons, canonical frame, lifted
//                skeleton, coarse mesh) -> coarse fit -> per-frame root poses
//   run_fine:    ... coarse -> motion and fine shape (tracking, then E-steps of the joint
//                solve alternating with the skeleton update, the M-step); from two
//                lifts where their near legs differ (lift_hypotheses), keeping the better
//   run_reconstruct: all phases (the same as run_fine, named for the user)
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "s3o/articulation/skinning.h"
#include "s3o/coarse/coarse_fit.h"
#include "s3o/coarse/coarse_shape.h"
#include "s3o/fine/motion_and_shape.h"
#include "s3o/skeleton_update/skeleton_update_options.h"
#include "s3o/core/progress.h"
#include "s3o/pipeline/model.h"
#include "s3o/pipeline/preprocess.h"

namespace s3o {

struct PhaseOptions {
  PreprocessOptions preprocess;  // footage, masks, working size, flow, cache folder, threads
  CoarseOptions coarse;          // 2D skeleton, canonical frame, lifting, coarse mesh
  CoarseFitOptions coarse_fit;   // the coarse fit to the canonical frame and neighbours
  SkinningOptions skinning;      // Gaussian bones
  FineOptions fine;              // motion and fine shape (its skeleton_update hook is set here)
  SkeletonUpdateOptions skeleton_update;  // the M-step, t_o = skeleton_update.merge_threshold
  bool learn_skeleton = true;    // run the M-step between the fine phase's E-steps
  // Algorithm 1's e1: the epoch of the skeleton's upsampling (< 0: the M-step as given
  // at every epoch).
  int upsample_epoch = -1;
  std::string out;               // the bundle folder to write
  bool reuse_cache = true;       // false: recompute phase results even when cached
  bool debug_pictures = true;    // write debug/ pictures into the bundle
  // The masks were made from a box (segmentation/), not given. Such masks miss parts the
  // footage holds badly (a pale leg on pale ground, a shaded belly) and fill gaps (between
  // the legs), so every fit's silhouette terms then use `box_mask_silhouette_loss`, which
  // gives up on large disagreements, in place of the fits' own (Huber at 8 px): a leg the
  // mask missed is left to the flow and the other frames instead of being pulled into the
  // body (dog end to end from a box: docs/BENCHMARKS.md, segmentation section). Given
  // masks keep the Huber loss, which measures better on them.
  bool masks_from_box = false;
  LossOptions box_mask_silhouette_loss{"cauchy", 8.0};
  // With masks made from a box, the fine phase's push on the mesh outside the mask
  // (EnergyOptions::outside, tracking and joint solve) is scaled by this. Such masks lose
  // more than they take (dog's dark far legs), and at full weight the push presses the
  // model's legs into the body where the mask lost them. Dog end to end at 1800 / 2000 /
  // 2200 vertices: PCK-T 69.9 / 68.6 / 62.9 at 1, 71.2 / 71.5 / 64.4 at 0.5
  // (docs/BENCHMARKS.md, segmentation section). Between 0 and 1.
  double box_mask_outside = 0.5;
  // With masks made from a box, the fine phase's tracking retrieves poses (fine/tracking.h,
  // RetrievalOptions) only when this is set. A poorly fitted frame is often one whose mask
  // lost a part, and a pose of another frame that fits the part-less silhouette better
  // takes the correspondence with it: dog end to end from a box at 2000 vertices, PCK-T
  // 71.9 without retrieval, 66.2 with it (8 frames took a retrieved pose;
  // docs/BENCHMARKS.md, segmentation section). Given masks keep it.
  bool box_mask_retrieval = false;
  // Which leg of each mirrored pair is nearer the camera is a guess the canonical frame's
  // silhouette cannot settle (coarse/lift.h, near_by_image; LASR keeps the best of 16
  // cameras for the same reason). With lift_hypotheses, when the image cues order some
  // pair otherwise than it was found, the fine phase runs from both lifts, the one asked
  // for (coarse.lift.near_by_image) and the other, and keeps the other only when its
  // agreement with the footage over the clip (FineReport::agreement, the pose hypotheses'
  // score) is lower by lift_margin. Twice the fine phase's time on such clips.
  bool lift_hypotheses = true;
  double lift_margin = 0.5;

  void Check() const;            // throws InputError naming the setting at fault
};

// The options the coarse fit and the fine phase run with: PhaseOptions' own, with the
// silhouette loss and the fine phase's outside weight of masks made from a box
// (masks_from_box) and the thread count set.
CoarseFitOptions effective_coarse_fit(const PhaseOptions& options);
FineOptions effective_fine(const PhaseOptions& options);

struct PhaseResult {
  std::string bundle;            // the folder written
  nlohmann::json summary;        // figures of the run, for the CLI and the add-on
};

// The coarse phase; its bundle shows the coarse model posed in every frame with the best
// per-frame root pose it has, and `canonical_frame` in reconstruction.json.
PhaseResult run_coarse(const PhaseOptions& options, const Progress& progress = {});

// The motion and fine-shape phase (with the skeleton update between its E-steps); its
// bundle is the reconstruction.
PhaseResult run_fine(const PhaseOptions& options, const Progress& progress = {});
PhaseResult run_reconstruct(const PhaseOptions& options, const Progress& progress = {});

// The settings of a run as recorded in the bundle (and keying the cache).
nlohmann::json phase_settings(const PhaseOptions& options);

// The coarse model of preprocessed footage, from the cache when it holds one for these
// inputs, settings and this build of the library. `entry` receives the cache folder.
ArticulatedModel coarse_model(const Preprocessed& pre, const PhaseOptions& options,
                              const Progress& progress, std::string* entry = nullptr,
                              bool* from_cache = nullptr);


}  // namespace s3o
