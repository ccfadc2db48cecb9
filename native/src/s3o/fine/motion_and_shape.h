// The motion and fine-shape phase (paper 3.3, 3.4 and Algorithm 1's loop; issue 5): from
// the coarse model, the per-frame root and bone motion and the canonical shape, so that
// the model posed in every frame covers the mask and moves with the optical flow.
//
// 1. Initialisation: the canonical frame keeps the coarse model's root pose; every other
//    frame is tracked outwards from it (fine/tracking.h), solving its root and bones
//    against its silhouette and the flow from its neighbour, with pose hypotheses where
//    it is ambiguous (fine/hypotheses.h).
// 2. The joint solve, in epochs (E-steps): rounds of ICP in which the correspondences are
//    re-found and then
//    - the motion of all frames and the focal length are solved (shape held), and
//    - after the warm-up epochs, the canonical shape is solved (motion held),
//    the blocks alternating because a solve of both at once couples every frame's motion
//    with every vertex (a dense system) while each alone is sparse, so the cost per round
//    grows linearly with the frames.
//    Between epochs the skeleton update (M-step, a hook the pipeline connects) may change
//    the skeleton, and every `resample_every` epochs the canonical mesh is evenly
//    resampled (fine/resample.h). E- and M-steps alternate until an M-step leaves the
//    skeleton as it was (Algorithm 1: until the skeleton stops changing); one more
//    E-step then ends the phase. `epochs` bounds the alternation.
// Terms: fine/energy_solve.h. Residuals are subsampled per frame (strides, with the frame
// and round as offsets), so that every frame costs the same.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "s3o/core/progress.h"
#include "s3o/fine/energy_solve.h"
#include "s3o/fine/resample.h"
#include "s3o/fine/tracking.h"
#include "s3o/flow/flow.h"
#include "s3o/footage/footage.h"
#include "s3o/pipeline/model.h"

namespace s3o {

// What one M-step did (FineOptions::skeleton_update).
struct SkeletonStep {
  bool model_changed = false;     // the model changed in any way: the next epoch starts from it
  bool skeleton_changed = false;  // the skeleton changed: the alternation goes on
};

struct FineOptions {
  TrackingOptions tracking = default_tracking();
  int epochs = 4;             // most E-steps of the joint solve (fewer when the skeleton settles)
  int warmup_epochs = 1;      // the first epochs move only the motion and the camera
  int rounds = 3;             // ICP rounds per epoch
  int motion_iterations = 8;  // Levenberg-Marquardt iterations of a motion solve
  int shape_iterations = 8;   // ... of a shape solve
  bool move_focal = true;     // the focal length moves with the motion (with its prior)
  int resample_every = 2;     // epochs between even resamplings after the warm-up (0: never)
  ResampleOptions resample;   // target 0: the coarse mesh's vertex count
  EnergyOptions energy = default_energy();
  int threads = 0;            // Ceres and OpenCV threads; 0 = all cores
  // The M-step (skeleton update), called after every epoch but the last with the model
  // as it stands; says whether it changed the model in any way (then the skin, the poses
  // and the Gaussian bones in the model must agree with its skeleton, and the next epoch
  // starts from that model) and whether it changed the skeleton. When it did not (or did
  // not change the model at all), the next epoch is the last. Unset: none, and all
  // `epochs` run.
  std::function<SkeletonStep(ArticulatedModel&, int epoch)> skeleton_update;

  static TrackingOptions default_tracking();
  static EnergyOptions default_energy();
  void Check() const;  // throws InputError naming the setting
};

// The fit's silhouette IoU at one point of the phase, for people to see where a clip's
// fit is won or lost.
struct FineStage {
  std::string name;          // "start", "tracked", "epoch 2", "resampled 2", "M-step 2"
  double mean_iou = 0;       // over the usable frames
  double canonical_iou = 0;  // of the canonical frame
};

struct FineReport {
  double tracking_seconds = 0, joint_seconds = 0;
  int hypotheses_tried = 0, hypotheses_taken = 0;
  int retrievals_tried = 0, retrievals_taken = 0;  // TrackingReport's
  // M-steps whose model was taken, and those of them that changed the skeleton (a bone
  // added, removed, re-parented or a joint moved).
  int model_updates = 0, skeleton_changes = 0, resamplings = 0;
  int epochs_run = 0;
  // The M-step (1-based) after which the skeleton stopped changing; 0 when it changed at
  // every M-step and the epoch budget ended the alternation (or there was no M-step).
  int settled_after = 0;
  double mean_iou = 0;  // over the usable frames, at the end
  // How well the end agrees with the footage over the clip, on the scale of the pose
  // hypotheses' score (fine/hypotheses.h's frame_agreement): the mean, over the frames
  // with flow from the one before, of the distance (truncated at 10 working pixels)
  // between where the flow carries the vertices seen there and where the model has them;
  // and agreement = 100 (1 - mean_iou) + mean_flow_error, lower is better. The pipeline
  // compares two fits of one clip by it (pipeline/phases.h, lift_hypotheses).
  double mean_flow_error = 0;
  double agreement = 0;
  // In order: the start (every frame in the canonical pose), after the tracking, after
  // each epoch, after each resampling and each M-step whose model was taken. The last is
  // the last epoch's, the end (its mean_iou is the one above).
  std::vector<FineStage> stages;
  // Of the joint solve: wall time of renders and correspondences, of building the
  // problems, of Ceres; residual blocks of the last motion and shape solves.
  double render_seconds = 0, build_seconds = 0, solve_seconds = 0;
  int motion_residuals = 0, shape_residuals = 0;
};

// The phase (see the top). `coarse` has one pose per frame of `footage` (its canonical
// frame's is used); `flow` may be empty (no flow terms). Reports progress as phase "fine"
// and checks cancel at least twice a second (Cancelled). Throws InputError when the
// canonical frame's mask is empty or the inputs do not match.
ArticulatedModel fit_motion_and_shape(const ArticulatedModel& coarse, const Footage& footage,
                                      const Flow& flow, const FineOptions& options = {},
                                      const Progress& progress = {}, FineReport* report = nullptr);

}  // namespace s3o
