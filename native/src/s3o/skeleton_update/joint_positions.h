// Joint positions and bone lengths (paper 3.4): the joint of bones i and j is the mean
// canonical position of the vertices V_ij whose skin weights for both are at least t_r
// (0.4); bone lengths then follow from the joints.
// In our skeleton a joint is a child's head, so:
//  - each child's head moves to its joint with its parent (kept where V_ij is empty); with
//    options.joints_along_edge only along the child's edge, to the level of that mean
//    (V_ij is a patch of skin, whose mean is off the bone);
//  - a bone with children ends at the joint of its continuing child (the child whose head
//    was nearest its tail), so its length is the distance between its two joints;
//  - a leaf (one joint only) ends at the far end of its part along its edge, so its length
//    is its part's reach from the joint (its old offset when it dominates no vertex);
//  - the root's head stays.
// The Gaussians are left as they are, and the motion keeps every local rotation
// (transfer_motion with the bones as their own sources): the posed mesh changes only where
// a joint with a rotation moved (motion_transfer.h says by how much).
#pragma once

#include "s3o/pipeline/model.h"
#include "s3o/skeleton_update/skeleton_edit.h"
#include "s3o/skeleton_update/skeleton_update_options.h"

namespace s3o {

struct JointUpdate {
  SkeletonEdit edit;
  int moved = 0;          // joints found from their vertices
  int kept = 0;           // joints with no vertex above t_r for both bones, left in place
  double max_shift = 0;   // largest move of a head or tail / the skeleton's extent
};

JointUpdate update_joints(const ArticulatedModel& model, const SkeletonUpdateOptions& options);

// The rig's leaves aimed at the tips of their parts, for the bundle once the skeleton is
// learned: each leaf's tail moves to the mean of the canonical vertices it dominates whose
// distance from its head is at least the options.leaf_tip_quantile quantile of theirs.
// update_joints() keeps a leaf along its old edge, whose direction the coarse skeleton took
// from the canonical frame's 2D skeleton and nothing corrects: on the rendered horse the
// neck's leaf pointed forward out of the chest while the neck rose. Heads, weights,
// Gaussians and motion stay, so the posed mesh does not change, only the rig; a leaf that
// dominates fewer than 4 vertices keeps its tail. It is not part of the M-step, where a
// leaf's geometry feeds growth, the length evidence and upsampling, and aiming the leaves
// there moved the fit (issue 6's note of 2026-12-24).
ArticulatedModel aim_leaves(const ArticulatedModel& model, const SkeletonUpdateOptions& options);

}  // namespace s3o
