// Carrying the motion across a change of the skeleton, so that the E-step resumes where it
// was (paper 3.4: the M-step changes the skeleton between E-steps).
//
// transfer_motion() re-expresses the poses on the new skeleton: every new bone takes the
// global rotation of its source bone in the old skeleton (a split section: the bone it was
// cut from; a merged bone: its heaviest member), and the new root takes its source's whole
// global transform. Local rotations follow as R_local(b) = R_global(parent)^T R_global(b).
// What this preserves, exactly (to rounding):
//  - the global transform of every new bone whose source's joint is unchanged relative to
//    the bones above it: all sections of a split bone carry the split bone's transform
//    (sections after the first get the identity local rotation), and the children of a
//    split bone keep theirs, so a split changes no posed vertex;
//  - the global rotation of every bone, always.
// What it cannot preserve: a bone whose pivot (head) moved, or whose parent now moves
// differently, keeps its rotation but is carried by its new joint, so its vertices move by
// (R_parent)(I - R_local)(new head - old head) or by the parent's difference; merging two
// bones that moved differently keeps one motion (the source's) for both parts.
//
// refit_motion() then solves, frame by frame, the poses whose posed mesh is closest (least
// squares over a spread of vertices) to a given posed mesh, starting from the current poses,
// so what transfer_motion() could not keep is recovered as well as the new skeleton allows.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "s3o/articulation/kinematics.h"
#include "s3o/articulation/skeleton.h"
#include "s3o/core/progress.h"
#include "s3o/pipeline/model.h"
#include "s3o/skeleton_update/skeleton_update_options.h"

namespace s3o {

// The poses (one per old pose) on `new_skeleton`. source: new_skeleton.size() entries, the
// old bone each new bone takes its motion from (0 <= source < old_skeleton.size()).
// Throws Error for an invalid skeleton, InputError for a source out of range or a pose of
// another bone count.
std::vector<FramePose> transfer_motion(const Skeleton& old_skeleton,
                                       const std::vector<FramePose>& old_poses,
                                       const Skeleton& new_skeleton,
                                       const std::vector<int>& source);

// How far a posed mesh is from another, relative to the target's extent (bounding-box
// diagonal of all frames).
struct PoseChange {
  double max = 0;  // largest vertex distance over all frames, / extent
  double rms = 0;  // root mean square vertex distance over all frames, / extent
};
// posed[t], target[t]: N x 3 each (T frames). Throws InputError when the shapes differ.
PoseChange pose_change(const std::vector<Eigen::MatrixXd>& posed,
                       const std::vector<Eigen::MatrixXd>& target);

// The posed vertices of every frame of the model (T matrices N x 3).
std::vector<Eigen::MatrixXd> posed_frames(const ArticulatedModel& model);

// The model's poses re-fitted so that its posed mesh of frame t is as close as possible to
// target[t] (N x 3, the same vertices), least squares over at most
// options.refit_max_vertices vertices per frame spread over the bones, Levenberg-Marquardt
// from the current poses for options.refit_iterations iterations. Frames whose posed mesh
// already matches (to 1e-9 of the extent) are left as they are. Frames are solved
// independently, in parallel over OpenCV's threads (same result for any thread count).
// Reports progress as phase "skeleton_update". Throws InputError when target has another
// frame or vertex count.
std::vector<FramePose> refit_motion(const ArticulatedModel& model,
                                    const std::vector<Eigen::MatrixXd>& target,
                                    const SkeletonUpdateOptions& options,
                                    const Progress& progress = {});

}  // namespace s3o
