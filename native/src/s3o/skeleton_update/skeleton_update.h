// The skeleton update: one M-step of the motion and fine-shape phase (paper 3.4 and
// Algorithm 1), which the fine phase alternates with its E-step until the skeleton stops
// changing. With the E-step's model, the footage and its optical flow it runs, as the
// options say (skeleton_update_options.h):
//   1. bone shifting (bone_shifting.h), to the motion parts of motion_evidence.h,
//   2. skeleton growth (skeleton_growth.h),
//   3. physically constrained refinement: merging bones that move as one, new joints where
//      a bone's length varies (refinement.h, from the evidence of motion_evidence.h,
//      measured once on the model as the E-step left it),
//   4. joint positions and bone lengths (joint_positions.h),
//   5. upsampling (upsample.h; Algorithm 1's e = e1 step, off by default),
// and then carries the model across (motion_transfer.h): skin weights recomputed from the
// Gaussians, and the motion re-fitted to the posed mesh the call started from, so that the
// next E-step resumes where the last one stopped.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "s3o/core/progress.h"
#include "s3o/fine/motion_and_shape.h"
#include "s3o/flow/flow.h"
#include "s3o/footage/footage.h"
#include "s3o/pipeline/model.h"
#include "s3o/skeleton_update/motion_evidence.h"
#include "s3o/skeleton_update/motion_transfer.h"
#include "s3o/skeleton_update/skeleton_growth.h"
#include "s3o/skeleton_update/skeleton_update_options.h"

namespace s3o {

struct DebugPicture {
  std::string name;  // file name for the bundle's debug/ folder, e.g. "skeleton_bones_00012.png"
  cv::Mat image;     // CV_8UC3
};

struct SkeletonUpdateResult {
  ArticulatedModel model;
  // The end parts' initial extents and the bones that came out of a new joint, to pass to
  // the next call (skeleton_growth.h).
  SkeletonHistory history;
  // Whether the skeleton changed: its structure (bones added, removed or re-parented), or
  // a joint moved by more than joint_tolerance of the skeleton's extent. The paper stops
  // alternating when it does not.
  bool changed = false;
  // Whether the model differs at all from the one the call started with: also when only
  // the Gaussians moved, the weights were recomputed or the motion was re-fitted. The fine
  // phase takes the model whenever it does, whether or not the skeleton changed.
  bool model_changed = false;
  bool structure_changed = false;
  double max_joint_shift = 0;  // largest head or tail move / extent (0 when the structure changed)
  int bones_before = 0, bones_after = 0;
  std::vector<std::string> changes;  // what each operation did, one line each
  // The evidence, for the model's bones as the call found them (names: theirs).
  std::vector<EdgeAgreement> agreement;
  std::vector<LengthVariation> length;
  std::vector<std::string> names_before;
  // The posed mesh against the one the call started from: with the motion as the
  // operations carried it (and the weights recomputed), and after the refit.
  PoseChange pose_change_carried;
  PoseChange pose_change;
  std::vector<DebugPicture> pictures;
  double seconds = 0;

  // Everything above but the model and pictures, for people and the bundle's settings.
  nlohmann::json summary() const;
};

// One M-step on `model` (posed in every frame of `footage`; `flow` its forward flow with
// forward-backward masks). Footage frames and masks may be empty (no mask test, pictures
// on black). Reports progress as phase "skeleton_update" and can be cancelled. Throws
// InputError for inputs that do not match the model, Error for an invalid model.
// Without a history, every end part's current extent is taken as its initial one (no
// growth in this call); pass result.history to the next call.
SkeletonUpdateResult skeleton_update(const ArticulatedModel& model, const Footage& footage,
                                     const Flow& flow, const SkeletonUpdateOptions& options,
                                     const Progress& progress = {});
SkeletonUpdateResult skeleton_update(const ArticulatedModel& model, const Footage& footage,
                                     const Flow& flow, const SkeletonHistory& history,
                                     const SkeletonUpdateOptions& options,
                                     const Progress& progress = {});

// The M-step as the fine phase's hook (fine/motion_and_shape.h: called after an epoch
// with the model; returns result.model_changed and result.changed, the skeleton's change
// that keeps the alternation going), with Algorithm 1's schedule:
// epochs before `upsample_epoch` (e1) run options.adapt_stage(), epoch e1
// options.upsample_stage(), later ones options.refine_stage(); upsample_epoch < 0 runs
// `options` as given at every epoch. The hook keeps the growth history between its calls
// and leaves each call's result (without the model) in *last when given. `footage` and
// `flow` are held by reference and must outlive the hook.
std::function<SkeletonStep(ArticulatedModel&, int)> skeleton_update_hook(
    const Footage& footage, const Flow& flow, const SkeletonUpdateOptions& options,
    int upsample_epoch, std::shared_ptr<SkeletonUpdateResult> last = nullptr,
    const Progress& progress = {});

}  // namespace s3o
