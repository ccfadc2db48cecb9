// Pose hypotheses for ambiguous frames (LASR keeps the best of 16 cameras; we keep the
// best of a few poses that explain a silhouette about equally well):
// - a limb swapped with its mirror partner (left and right legs exchanged), one limb group
//   at a time: a silhouette cannot tell which of two crossing legs is in front;
// - the whole body mirrored in depth (seen from its other side): the root becomes
//   D R_0 M (D the camera's depth reflection, M the canonical z reflection); a symmetric
//   body projects almost the same;
// - the body turned about the camera's vertical axis through the root (front and back
//   exchanged), for views from the front or the back.
// A swapped or mirrored bone c takes its partner d's rotation carried over by the
// symmetry maps of fine/shape_symmetry.h (A_b maps bone b onto its partner, A = Q M):
//   R'_c = A_parent(c)^-1 R_d A_c,
// which puts c where the depth-mirror image of d was (for a body symmetric in the rest
// pose, A = M and R'_c = M R_d M: angle-axis (x, y, z) -> (-x, -y, z)).
// The tracker solves each hypothesis briefly and keeps the one that fits best
// (frame_agreement: silhouette IoU and the flow's agreement with the motion).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "s3o/articulation/kinematics.h"
#include "s3o/articulation/skeleton.h"
#include "s3o/fine/energy_solve.h"

namespace s3o {

// Groups of symmetric pairs that move together: the pairs of one limb (a pair whose bones'
// parents form a pair belongs to the parent pair's group). Each group lists pair indices.
std::vector<std::vector<int>> limb_groups(const Skeleton& skeleton,
                                          const std::vector<std::array<int, 2>>& symmetric_bones);

// The angle-axis of M R(w) M, M = diag(1, 1, -1).
Eigen::Vector3d mirrored_rotation(const Eigen::Vector3d& w);

// The pose with the pairs of `pairs` (indices into state.symmetric_bones) exchanged.
FramePose swap_limbs(const FitState& state, const FramePose& pose, const std::vector<int>& pairs);

// The pose of the body seen from its other side (see the top).
FramePose mirror_in_depth(const FitState& state, const FramePose& pose);

// The pose turned by pi about the camera's vertical axis through the root's origin.
FramePose turn_around(const FramePose& pose);

struct HypothesisOptions {
  bool limbs = true;          // one hypothesis per limb group with symmetric partners, and all at once
  bool mirror = false;        // the body mirrored in depth
  bool turn = false;          // the body turned front to back
  // Try hypotheses when a frame's IoU after its first solve is below this, or when two
  // mirror limbs come within `overlap` of their radius of each other in the image (their
  // order is ambiguous there); always when `always`.
  double retry_iou = 0.85;
  double overlap = 1.0;
  bool always = false;
  // A hypothesis replaces the current pose only when its score is lower by this margin.
  double margin = 0.5;
  void Check() const;  // throws InputError naming the setting
};

struct Hypothesis {
  std::string name;
  FramePose pose;
};

// The hypotheses of a pose (the pose itself first, named "as is").
std::vector<Hypothesis> pose_hypotheses(const FitState& state, const FramePose& pose,
                                        const HypothesisOptions& options);

// How well frame t agrees with its observations: silhouette IoU, and the mean (truncated
// at `truncate` pixels) distance between where the flow from frame `from` carries the
// vertices visible in `from` and where frame t has them (0 without flow). score =
// 100 (1 - IoU) + flow_error.
struct Agreement {
  double iou = 0;
  double flow_error = 0;
  int flow_points = 0;
  double score = 0;
};
Agreement frame_agreement(const FitState& state, const Observations& observations, int t, int from,
                          double truncate = 10.0, const std::shared_ptr<const RayDevice>& device = nullptr);

// Whether two mirror limbs of frame t overlap in the image (their bones' projected
// segments come within `overlap` times the sum of their projected radii).
bool limbs_overlap(const FitState& state, int t, double overlap);

}  // namespace s3o
