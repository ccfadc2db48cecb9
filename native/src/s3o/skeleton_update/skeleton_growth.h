// Skeleton growth (paper 3.4): the coarse shape misses fine extremities that the E-step
// then grows (legs lengthen, a tail appears), so an end part whose extent has grown past
// growth_factor (2) times its initial value is split into k sections along its edge:
//  - end part: the vertices dominated (argmax of W) by a leaf bone other than the root;
//  - its edge direction d: from the connected point (the bone's head) to its endpoint (the
//    tail), normalised; its extent: the range of the part's projections onto d;
//  - the projections from the head (0) to the farthest vertex are cut into k equal
//    sections (vertices behind the head go to the first); a new bone stands at each
//    section, its Gaussian centred at the section's centroid, the joints between sections
//    at the midpoints of consecutive centroids, the first section's head at the old head,
//    the last tail as far beyond the last centroid as its head is before it.
// The initial extents are state that outlives one call: the caller keeps a SkeletonHistory
// (the extent of every end part when it was first seen, by bone name) and passes it to
// every call; a leaf not in it has its current extent recorded and does not grow in that
// call. The model header (pipeline/model.h) is not ours to extend, and names survive the
// re-indexing of bones by other operations.
#pragma once

#include <map>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "s3o/pipeline/model.h"
#include "s3o/skeleton_update/skeleton_edit.h"
#include "s3o/skeleton_update/skeleton_update_options.h"

namespace s3o {

struct SkeletonHistory {
  std::map<std::string, double> end_extent;  // leaf bone name -> initial extent, canonical units
  // Names of the bones that came out of a new joint (both sections of every bone
  // create_joints() split), so that with SkeletonUpdateOptions::split_once they are not
  // cut again by later calls (skeleton_update.cc).
  std::set<std::string> jointed;

  nlohmann::json to_json() const;
  // Throws InputError for a damaged history.
  static SkeletonHistory from_json(const nlohmann::json& j);
};

// The extent of bone b's part along b's edge (0 when it dominates fewer than 2 vertices or
// has no length).
double end_part_extent(const ArticulatedModel& model, int b);

// Leaf bones other than the root, ascending.
std::vector<int> end_bones(const Skeleton& skeleton);

// The model with every end part that grew past growth_factor times its initial extent
// split into growth_sections sections (with options.symmetric, a leaf's mirror grows with
// it). Motion and weights are carried (skeleton_edit.h: the posed mesh does not change).
// `history` is read and updated: extents recorded for new leaves, entries of bones that
// are no longer leaves dropped. Throws InputError when history is null.
SkeletonEdit grow_skeleton(const ArticulatedModel& model, SkeletonHistory* history,
                           const SkeletonUpdateOptions& options);

}  // namespace s3o
