// Physically constrained refinement (paper 3.4):
// (1) bones that move as one merge: a parent and child whose 2D motion directions F^B
//     (eq. 2) keep a cosine similarity above t_o in the frames of evidence
//     (motion_evidence.h: both visible, at least one moving; at least min_evidence_frames
//     of them; the merge_quantile of the frames' similarities, the minimum when it is 0,
//     as in the paper; by default of their motion relative to the body, see
//     edge_agreement()) are fused;
// (2) a new joint is created where a bone's length varies: a bone whose flow-tracked
//     length varies by more than t_d (motion_evidence.h) is split at its middle, the new
//     joint being the mean of its two joints as in the paper.
//
// Merging decides every parent-child edge on the evidence measured before any merge and
// fuses the connected groups of accepted edges. The result does not depend on the order of
// the edges, and lowering t_o only adds accepted edges, so a lower t_o never gives more
// bones (the paper's granularity control, 0.99 / 0.95 / 0.90).
#pragma once

#include <vector>

#include "s3o/pipeline/model.h"
#include "s3o/skeleton_update/motion_evidence.h"
#include "s3o/skeleton_update/skeleton_edit.h"
#include "s3o/skeleton_update/skeleton_update_options.h"

namespace s3o {

// Whether each parent-child edge (one per non-root bone, as edge_agreement()) is accepted
// for merging under options (merge_threshold, min_evidence_frames, symmetric).
std::vector<uint8_t> merge_edges(const ArticulatedModel& model,
                                 const std::vector<EdgeAgreement>& agreement,
                                 const SkeletonUpdateOptions& options);

// The model with the bones of every connected group of accepted edges merged
// (skeleton_edit.h merge_groups: the merged bone keeps the motion of its heaviest member;
// the posed mesh is unchanged in the frames where the members moved alike, and elsewhere
// the lighter members follow the heaviest). `evidence`: for this model's bones.
SkeletonEdit merge_bones(const ArticulatedModel& model, const MotionEvidence& evidence,
                         const SkeletonUpdateOptions& options);

// The model with every measured bone whose length varies by more than t_d (with
// options.symmetric: the larger of its and its mirror's variation) split at its middle,
// the largest variations first while the skeleton stays within max_bones; bones whose
// `skip` entry is set (may be empty) are left alone, as are bones whose halves would be
// shorter than min_section_length of the skeleton's extent. Motion and weights are carried
// exactly.
SkeletonEdit create_joints(const ArticulatedModel& model, const MotionEvidence& evidence,
                           const SkeletonUpdateOptions& options,
                           const std::vector<uint8_t>& skip = {});

}  // namespace s3o
