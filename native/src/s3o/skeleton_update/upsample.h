// Upsampling of the skeleton (paper Algorithm 1, the e = e1 step, and Figure 6: "we then
// upsample the skeleton points for greater detail before applying final physical
// constraints"): every bone becomes upsample_sections bones of equal length, so that the
// merging that follows can keep the cuts where the body bends and fuse the rest, finding
// joints the coarse skeleton did not have.
#pragma once

#include "s3o/pipeline/model.h"
#include "s3o/skeleton_update/skeleton_edit.h"
#include "s3o/skeleton_update/skeleton_update_options.h"

namespace s3o {

// Bones are cut in index order while the skeleton stays within max_bones. Motion and
// weights are carried exactly (the posed mesh does not change); each section's Gaussian is
// derived from its geometry.
SkeletonEdit upsample_skeleton(const ArticulatedModel& model, const SkeletonUpdateOptions& options);

}  // namespace s3o
