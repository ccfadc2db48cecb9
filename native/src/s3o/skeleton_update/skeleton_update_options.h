// The settings of the skeleton update (paper 3.4, the M-step), shared by all of its
// operations: bone shifting, skeleton growth, physically constrained refinement (merging,
// new joints), joint positions, upsampling, and how motion and weights are carried across.
#pragma once

#include <vector>

#include "s3o/articulation/skinning.h"
#include "s3o/render/ray_scene.h"

namespace s3o {

struct SkeletonUpdateOptions {
  // Which operations one call of skeleton_update() runs, in this order: shift, grow,
  // merge, split (new joints), joints, upsample. Algorithm 1 of the paper runs shift +
  // grow while e < e1, upsample alone at e == e1 and merge + split + joints after it;
  // the lead's schedule sets these flags per call (adapt_stage(), upsample_stage() and
  // refine_stage() below give the three).
  bool shift = true;
  bool grow = true;
  bool merge = true;
  bool split = true;
  bool joints = true;
  bool upsample = false;

  // Bone shifting moves each Gaussian to the part it dominates; with motion_parts the part
  // is the vertices whose optical flow the bone's own rigid motion explains best, when it
  // does so better than their dominant bone by part_margin pixels per frame
  // (motion_evidence.h, vertex_part); each frame's miss is capped at part_cap_noise times
  // its noise. false: the paper's part, the vertices the bone dominates. (s3o reconstruct
  // --threads 1, then scripts/evaluate, PCK-T with / without: dog 76.2 / 74.2, creature-s2
  // 80.1 / 78.2, creature-s1 85.0 / 84.1, horse-gallop 70.7 / 73.2. Fitting the Gaussian's
  // shape to the part as well measured worse: 74.3, 78.8, 82.1.)
  bool motion_parts = true;
  double part_margin = 0.5;
  double part_cap_noise = 3.0;

  // Skeleton growth: an end part (the vertices a leaf bone dominates) whose extent along
  // its edge exceeds growth_factor times its initial extent is split into
  // growth_sections sections (k) along the edge.
  double growth_factor = 2.0;
  int growth_sections = 2;

  // Merging (t_o, the user's granularity control): a parent and child whose 2D motion
  // directions F^B (paper eq. 2) keep a cosine similarity above merge_threshold over the
  // frames of evidence become one bone. The paper shows 0.99, 0.95 and 0.90; lower merges
  // more and gives coarser skeletons (never more bones: refinement.h). The default is the
  // finest of the three: with the frames weighted by their motion (merge_weight_by_motion)
  // it gives five of the eight bench clips the figures that 0.95 gave them unweighted
  // (docs/BENCHMARKS.md, granularity), while 0.95 and 0.90 now give coarser skeletons.
  double merge_threshold = 0.99;
  // A frame pair is evidence for a parent-child pair when both are visible (visible skin
  // weight at least min_visible_weight and at least min_visible_fraction of the bone's
  // total) and at least one of them moves: its mean flow is at least min_motion pixels.
  // A frame where both are still carries no evidence.
  double min_motion = 0.5;
  double min_visible_weight = 3.0;
  double min_visible_fraction = 0.1;
  // Compare the bones' motion relative to the body (the root's fitted motion taken out of
  // the flow) rather than the raw flow, which on real footage points the same way for
  // every part (motion_evidence.h edge_agreement()); false: the paper's raw F^B.
  bool merge_relative_to_root = true;
  // A bone moves relative to the body when its mean flow exceeds this many times the
  // frame's noise (the median disagreement between the flow and the model's own motion).
  double motion_noise_factor = 1.0;
  // The paper merges when the similarity stays above t_o in every frame (the minimum over
  // the frames of evidence). On real footage one frame where the fit slipped or the flow
  // failed (we measured cosines of -0.9 on nearly every edge of the dog clip in one such
  // frame) then vetoes every merge, and t_o loses its effect; so we compare this quantile
  // of the frames' similarities with t_o instead (0 is the paper's minimum; 0.1 ignores
  // the worst tenth of the frames).
  double merge_quantile = 0.1;
  // Each frame's cosine counts in that quantile by (m / gate)^2, m the larger of the two
  // motions compared and gate the frame's noise level above (frames where both move with
  // the body count 1): a direction's error is about the noise over the motion, and the
  // weight is the inverse of its variance. Unweighted, a rigid pair's worst tenth is its
  // frames of least motion, the quantiles of real clips bunch below 0.95, and t_o barely
  // acts (bones at t_o 0.99 / 0.95 / 0.90, s3o reconstruct --merge-threshold T: dog
  // 18/18/15, horsejump-high 23/23/23; weighted: 18/15/13 and 23/19/17). false: every
  // frame counts 1.
  bool merge_weight_by_motion = true;
  // A pair (for merging) or a bone (for a new joint) with fewer frames of evidence is left
  // as it is (no evidence, no change).
  int min_evidence_frames = 3;

  // New joints (t_d): a bone whose length, as the optical flow sees it, varies by more than
  // length_threshold (relative) is split at its middle. The variation is reversible: the
  // part must shorten and lengthen again (or the reverse) by that much, as a joint that
  // flexes and extends does; the flow's drift, which goes one way, is not counted. A frame
  // pair changes the length by at most length_step_limit (log), so that a frame where the
  // fit slipped cannot fake a bend.
  double length_threshold = 0.1;
  double length_step_limit = 0.1;
  // A bone that came out of a new joint (either section) gets no further joint in later
  // calls (the history remembers them, skeleton_growth.h). The paper does not say; we
  // measured on the rendered creature that the flow-tracked length of the two rigid halves
  // of a leg split at its knee still varies by 15-36% (thin, fast, overlapping legs give
  // noisy flow), above any t_d that still finds the knees, so that every M-step cut each
  // leg again (4-5 bones against 2 true). Growth and merging are not limited by it.
  bool split_once = true;
  // A new joint goes only where both sections are at least min_section_length of the
  // skeleton's extent (bounding-box diagonal) long. A shorter bone spans too few pixels for
  // the flow to tell a bend from noise: on the rendered creature (seed 2) the hind legs,
  // which the coarse skeleton already cuts into four, were cut again into seven bones (four
  // of them shorter than 4.5% of the extent) against two true ones. 0 = no floor.
  double min_section_length = 0.045;
  // The head-end and tail-end vertex groups of a part are the first and last
  // length_group_fraction of its rigid core's extent along the bone, each needing at least
  // min_group_vertices visible vertices in a frame pair, and a projected distance of at
  // least min_projected_length pixels between them, for that pair to count.
  // Only the part's rigid core counts (the vertices whose weight for the bone is at least
  // length_core_weight; the more firmly held half of the part when that leaves too few):
  // near a joint the skinning blends two bones and would fake a change of length.
  double length_group_fraction = 1.0 / 3.0;
  double length_core_weight = 0.75;
  int min_group_vertices = 3;
  double min_projected_length = 8.0;

  // Joint positions (t_r): a joint is the mean canonical position of the vertices whose
  // skin weights for both of its bones are at least joint_weight_threshold.
  double joint_weight_threshold = 0.4;
  // Those vertices lie on the surface, and where two Gaussian bones meet they cover only
  // part of the limb's girth (a few vertices, on one side), so their mean
  // sits on the skin, off the bone: it says how far along the child bone the two parts
  // meet, not where across it the joint is. With joints_along_edge the joint slides along
  // the child's edge to that level and keeps its place across it; false: the paper's mean.
  // (s3o reconstruct --threads 1 on dog, then scripts/evaluate: PCK-T 74.2 with it, 68.2
  // at the commit before it, where the paper's mean moved the neck's joint up to the skin.)
  bool joints_along_edge = true;

  // The rig's leaves, once the skeleton is learned (aim_leaves() in joint_positions.h): each
  // leaf's tail goes to the tip of its part, the mean of the vertices it dominates whose
  // distance from its head is at least the leaf_tip_quantile quantile of theirs.
  bool aim_leaves = true;
  double leaf_tip_quantile = 0.9;

  // Upsampling: every bone becomes upsample_sections bones of equal length.
  int upsample_sections = 2;

  // No operation makes the skeleton larger than this (growth, new joints and upsampling
  // stop at it).
  int max_bones = 128;

  // Carrying the model across. The operations themselves carry the skin weights exactly
  // (a split bone's weight is shared among its sections, merged bones' weights add up),
  // so that with the motion re-expressed the posed mesh is unchanged where that is
  // possible. At the end of skeleton_update():
  //  - recompute_weights: W = skinning_weights(V, Gaussians), the model's invariant (and
  //    the way bone shifting takes effect);
  //  - refit_motion: the poses are re-fitted (least squares, per frame) to the posed mesh
  //    the call started from, which absorbs what the weights and moved joints changed.
  SkinningOptions skinning;
  bool recompute_weights = true;
  bool refit_motion = true;
  int refit_iterations = 20;
  int refit_max_vertices = 600;  // per frame, spread over the bones

  // Flow evidence: vertices visible in frame t (Embree ray casting), inside the mask and,
  // when reliable_flow_only, on a pixel the forward-backward check marks reliable.
  VisibilityOptions visibility;
  bool reliable_flow_only = true;
  // Mirrored bones (ArticulatedModel::symmetric_bones) decide together: a mirrored pair of
  // edges merges when both sides' frames of evidence, pooled, qualify; a mirrored pair of
  // bones gets a new joint or grows when either does.
  bool symmetric = true;

  // skeleton_update() reports the skeleton as changed when its structure changed or a
  // joint moved by more than joint_tolerance times the skeleton's extent.
  double joint_tolerance = 0.01;

  // Frames of the debug pictures; empty: the canonical frame.
  std::vector<int> debug_frames;
  bool debug_pictures = true;

  void Check() const;  // throws InputError naming the setting at fault

  // The three stages of Algorithm 1 with these settings otherwise.
  SkeletonUpdateOptions adapt_stage() const;     // e < e1: shift + grow (+ joints)
  SkeletonUpdateOptions upsample_stage() const;  // e == e1: upsample
  SkeletonUpdateOptions refine_stage() const;    // e > e1: merge + split + joints (+ shift)
};

}  // namespace s3o
