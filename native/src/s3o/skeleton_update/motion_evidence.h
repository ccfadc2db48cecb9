// What the optical flow says about the bones, for the physically constrained refinement
// (paper 3.4): per frame pair (t, t + 1),
//
// 1. the 2D motion direction of every bone, F^B_b = sum_n W[n, b] F^S_n V_n (paper eq. 2,
//    articulation/bone_motion.h), over the vertices that are visible in frame t (Embree),
//    inside frame t's mask and, by default, on a pixel whose flow passed the
//    forward-backward check; merging compares these between a parent and its child
//    (edge_agreement below): by default after taking out the body's motion, because on
//    real footage the camera's pan and the subject's run make every part's flow point the
//    same way (on the DAVIS dog most parent-child cosines of the raw F^B are above 0.95
//    in most frames, legs included), which says nothing about whether they articulate.
//
// 2. how the length of every bone changes as the flow sees it. Our bones are rigid and
//    their joints never come apart, so a fitted bone's own length never varies; what the
//    paper's "Length(B^f)" detects is a part that is really two (it bends in the middle).
//    We measure it from the data: the part's rigid core (the vertices the bone dominates
//    with a weight of at least length_core_weight, away from the joints where skinning
//    blends bones) has a head-end and a tail-end group (the first and last third of its
//    extent along the bone, in canonical space). In each frame pair (t, t + 1), over the
//    groups' visible vertices (the same ones in every term), with p the model's posed
//    projections in frame t, q = p + F^S where the flow takes them, and r, r' the
//    projections of the same vertices moved by the part's own rigid bone G_b in frames t
//    and t + 1 (the model's prediction for the part, without the skinning's blending),
//        log rho = log(|q_tail - q_head| / |p_tail - p_head|)
//                - log(|r'_tail - r'_head| / |r_tail - r_head|)
//    is the change of the part's end-to-end distance that the flow sees, less the change
//    the rigid bone explains (foreshortening as it turns out of the image plane). Its
//    sum over the clip,
//        Lambda(t) = sum_{s < t} log rho_s,
//    is the log of the part's length, as the flow tracks it, relative to the rigid bone's.
//    The flow is sampled where the model puts the vertices, so an error of the model's
//    position enters only through the flow at a nearby point of the same part. A rigid
//    part keeps Lambda near 0; a part bending by theta in its middle moves it by about
//    log cos(theta / 2). Each log rho is clipped to +-length_step_limit, and the
//    variation is the reversible range of Lambda: exp(min(rise, fall)) - 1, with rise the
//    largest increase of Lambda to a later frame and fall the largest decrease, so that a
//    joint that flexes and extends counts and a drift of the flow (one way) does not; it is
//    compared with t_d. We chose this over the residual of the best 2D similarity per frame pair because
//    that residual sees only one frame pair's change of the bend (small next to the flow's
//    noise), while the tracked distance accumulates the bend over the clip.
//
// Still frames carry no evidence: a frame pair counts for a length only when the part's
// visible vertices move by min_motion pixels on average, and for a pair of bones only
// when one of them does.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "s3o/core/progress.h"
#include "s3o/flow/flow.h"
#include "s3o/footage/footage.h"
#include "s3o/pipeline/model.h"
#include "s3o/skeleton_update/skeleton_update_options.h"

namespace s3o {

struct MotionEvidence {
  // (T - 1) x B each, row t for the frame pair (t, t + 1).
  Eigen::MatrixXd flow_x, flow_y;   // F^B (eq. 2), pixels times skin weight
  // eq. 2 of the flow the vertices would have moving with the root alone (the model's
  // fitted body motion), to take the body's motion out of the comparison
  Eigen::MatrixXd root_flow_x, root_flow_y;
  Eigen::VectorXd noise;            // T - 1: median |flow - the model's own motion|, pixels
  Eigen::MatrixXd visible_weight;   // sum of W[n, b] over the vertices used
  Eigen::MatrixXd length_log_ratio;  // log rho (0 where length_valid is 0)
  Eigen::MatrixXi length_valid;      // 1 where the frame pair measured the length
  Eigen::VectorXd total_weight;      // B: sum of W[n, b] over all vertices
  std::vector<uint8_t> measured;     // B: 0 for a bone the evidence knows nothing of
  // Motion parts (the parts bone shifting moves the Gaussians to, bone_shifting.h): the bone
  // whose own rigid motion explains a vertex's optical flow best. For a vertex visible with
  // reliable flow in frame pair t, each candidate bone b (the bones of its skin weights, and
  // its dominant bone's parent and children) predicts the flow
  //     p_b = proj(G_b(t + 1) G_b(t)^-1 X_n(t)) - proj(X_n(t)),
  // and costs min(|F^S_n - p_b|, part_cap_noise * max(1, noise_t)) pixels. The vertex goes
  // to the cheapest candidate when that explains its flow better than its dominant bone by
  // part_margin pixels per frame on average, over min_evidence_frames frame pairs or more,
  // and stays with its dominant bone otherwise. Skin weights from Gaussians sized by the
  // coarse skeleton leave the top of a limb (a thigh inside the body's outline) to the body's
  // large Gaussian, although it swings with the leg; its motion hands it back to the leg.
  // N entries, -1 where the flow does not decide (too few frames); empty when
  // options.motion_parts is off, and after remap_evidence() (its bones are the measured ones).
  std::vector<int> vertex_part;

  int num_pairs() const { return static_cast<int>(flow_x.rows()); }
  int num_bones() const { return static_cast<int>(total_weight.size()); }
};

// The evidence of the model's bones in its posed frames. Throws InputError when the flow
// does not have one field per frame pair of the model's size, or the footage's masks do not
// match (masks are optional: without them the mask test is skipped).
MotionEvidence measure_motion(const ArticulatedModel& model, const Footage& footage,
                              const Flow& flow, const SkeletonUpdateOptions& options,
                              const Progress& progress = {});

// The evidence for the bones of an edited model: bone b takes old bone origin[b]'s
// evidence (origin as SkeletonEdit::origin), or none when origin[b] is -1.
MotionEvidence remap_evidence(const MotionEvidence& evidence, const std::vector<int>& origin);

// How bone c and its parent moved together: cos(F^B_parent, F^B_child) over the frames
// of evidence (both visible, at least one moving by min_motion). With
// options.merge_relative_to_root (default) the flows are the bones' mean flows less the
// flow the root's motion gives them: when neither moves relative to the body by more than
// the frame's noise (max(min_motion, motion_noise_factor * noise)) they move together
// (similarity 1); otherwise the cosine of their relative motions (one still relative to
// the body and the other not: disagreement). Without it, the paper's cosine of the raw
// F^B, frames without motion above the noise carrying no evidence. Each frame's cosine
// carries its weight in the quantile (SkeletonUpdateOptions::merge_weight_by_motion).
struct EdgeAgreement {
  int parent = -1, child = -1;
  double similarity = 1;      // its options.merge_quantile quantile (compared with t_o)
  double min_similarity = 1;  // its minimum (the paper's statistic)
  int frames = 0;             // frame pairs of evidence
  std::vector<double> cosines;  // the frames' similarities, ascending (frames of them)
  std::vector<double> weights;  // each one's weight in the quantile, in the same order
};
// The agreement of the frame similarities `cosines` (any order), each counting by its
// weight (`weights`, positive, one per cosine; all 1 when empty): their count, minimum
// and weighted `quantile` quantile, the smallest cosine whose running weight from the
// lowest exceeds `quantile` of the total (with equal weights, sorted element
// floor(quantile * n) when quantile * n is not whole). parent and child are left unset.
EdgeAgreement agreement_of(std::vector<double> cosines, double quantile,
                           std::vector<double> weights = {});
// One entry per non-root bone (index c - 1 for bone c). Bones without measurements get
// frames = 0.
std::vector<EdgeAgreement> edge_agreement(const ArticulatedModel& model,
                                          const MotionEvidence& evidence,
                                          const SkeletonUpdateOptions& options);

// How much each bone's length varies as the flow sees it.
struct LengthVariation {
  double variation = 0;  // exp(min(rise, fall)) - 1, relative (see the top)
  double range = 0;      // exp(max Lambda - min Lambda) - 1, the paper's max - min
  int frames = 0;        // frame pairs that measured it
};
std::vector<LengthVariation> length_variation(const MotionEvidence& evidence,
                                              const SkeletonUpdateOptions& options);

}  // namespace s3o
