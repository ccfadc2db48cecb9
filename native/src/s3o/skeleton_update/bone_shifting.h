// Bone shifting (paper 3.4): the mesh moves during the E-step, so each bone's Gaussian
// centre moves to the centroid of the semi-rigid part it dominates,
//   C_b = mean of X_n over I_b,   I_b = {n : argmax_b' W[n, b'] = b}  (W one-hot).
#pragma once

#include <vector>

#include "s3o/pipeline/model.h"
#include "s3o/skeleton_update/skeleton_edit.h"
#include "s3o/skeleton_update/skeleton_update_options.h"

namespace s3o {

// The model with its Gaussian centres shifted; a bone that dominates no vertex keeps its
// centre. motion_part (N entries, or empty): where it is not -1, the bone whose motion the
// vertex follows (MotionEvidence::vertex_part), which then takes the vertex into its part in
// place of the bone that dominates it. With options.recompute_weights the skin weights are
// recomputed from the moved Gaussians (the shift acts through them); the skeleton and the
// poses are unchanged, so the posed mesh changes only as the weights do. origin: every bone
// continues itself. Throws InputError when motion_part does not match the model.
SkeletonEdit shift_bones(const ArticulatedModel& model, const SkeletonUpdateOptions& options,
                         const std::vector<int>& motion_part = {});

}  // namespace s3o
