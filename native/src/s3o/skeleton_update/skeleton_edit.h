// The common machinery of the skeleton update's operations: a structural edit of the
// skeleton (bones split into chains of sections, groups of bones merged into one, joints
// moved) that carries the rest of the model across, so that every operation
//  - keeps a valid tree (Skeleton::Check: one root at 0, parents first, unique names);
//  - carries the skin weights exactly: a merged bone gets the sum of its members' columns;
//    a split bone's column is shared among its sections by their Gaussians' densities,
//    keeping at most SkinningOptions::max_influences bones per vertex and each old bone's
//    total weight per vertex;
//  - carries the motion with transfer_motion() (motion_transfer.h), each new bone taking
//    the motion of its source;
// so that a split (sections share one motion) leaves every posed vertex where it was.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "s3o/pipeline/model.h"
#include "s3o/skeleton_update/skeleton_update_options.h"

namespace s3o {

// The result of an operation: the new model, and for each of its bones the old bone it
// continues unchanged (same part of the body; -1 for a new section or a merged bone), and
// what changed, one line per change for people.
struct SkeletonEdit {
  ArticulatedModel model;
  std::vector<int> origin;           // B_new
  std::vector<std::string> changes;  // empty: nothing changed
  bool changed() const { return !changes.empty(); }
};

// One bone of an edit, described against the old model.
struct EditedBone {
  Bone bone;        // bone.parent indexes the edit's list of bones (-1: the root)
  int source = -1;  // old bone whose motion it takes
  int origin = -1;  // as SkeletonEdit::origin
  // Its Gaussian: a copy of the old bone `keep_gaussian`'s; or derived from the new bone's
  // geometry (gaussian_bones_from_skeleton, options.skinning), its centre moved to
  // `center` when has_center; or `given`.
  enum class GaussianFrom { kKeep, kDerive, kGiven };
  GaussianFrom gaussian = GaussianFrom::kKeep;
  int keep_gaussian = -1;
  bool has_center = false;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d given_center = Eigen::Vector3d::Zero();
  Eigen::Matrix3d given_orientation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d given_scales = Eigen::Vector3d::Ones();
  // Its skin weights: the sum of these old bones' columns, or (share_of >= 0) a share of
  // that old bone's column, divided among all the bones sharing it.
  std::vector<int> weight_of;
  int share_of = -1;
};

// The model with `bones` (any order in which the root is unique; they are put parents
// first, keeping the given order where it already is), `symmetric` pairs (indices into
// `bones`) and the old model's shape, camera and frames. Throws Error when the bones do
// not form a tree.
SkeletonEdit apply_edit(const ArticulatedModel& old, const std::vector<EditedBone>& bones,
                        const std::vector<std::array<int, 2>>& symmetric,
                        std::vector<std::string> changes, const SkeletonUpdateOptions& options);

// Every bone as it is (the identity edit), to change from.
std::vector<EditedBone> unchanged_bones(const ArticulatedModel& model);

// Bone `bone` cut into joints.size() - 1 >= 1 sections: section i runs from joints[i] to
// joints[i + 1] (joints[0] should be the bone's head); the first keeps the bone's name and
// motion, the others are its descendants in a chain with the identity local rotation.
// `centers`: the sections' Gaussian centres (empty: the middle of each section).
struct BoneSplit {
  int bone = -1;
  std::vector<Eigen::Vector3d> joints;
  std::vector<Eigen::Vector3d> centers;
};
// The bones of `splits` cut at once (each bone at most once); each child of a split bone
// hangs from the section nearest its head. Throws InputError for a bone out of range, a
// bone split twice or fewer than 2 joints.
SkeletonEdit split_bones(const ArticulatedModel& model, const std::vector<BoneSplit>& splits,
                         const SkeletonUpdateOptions& options);

// Groups of bones merged into one bone each. group[b] (B entries): the topmost bone of
// b's group (b itself when b is not merged); every group must be connected through
// parent-child links. The merged bone takes the group's place in the tree, the name and
// motion of its member with the most skin weight, the head of the topmost member and the
// tail at the end of the chain of members that go on from their parent's tail end, the sum
// of the members' skin weights, and the Gaussian matching the members' Gaussians' mixture
// (weighted by their total skin weight) in mean and covariance. Throws InputError for a group that is not connected.
SkeletonEdit merge_groups(const ArticulatedModel& model, const std::vector<int>& group,
                          const SkeletonUpdateOptions& options);

// A name not in `taken`: `base` itself, else base.2, base.3, ...
std::string unique_name(const std::string& base, const std::vector<std::string>& taken);

// The extent of the skeleton: bounding-box diagonal of its heads and tails.
double skeleton_extent(const Skeleton& skeleton);

// The mirror of each bone from ArticulatedModel::symmetric_bones (B entries; -1: none).
std::vector<int> mirror_bones(const ArticulatedModel& model);

// The vertices each bone dominates (W one-hot by argmax, ties to the lower bone): B lists.
std::vector<std::vector<int>> dominated_vertices(const Eigen::MatrixXd& W);

}  // namespace s3o
