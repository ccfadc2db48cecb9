#include "s3o/skeleton_update/skeleton_update_options.h"

#include <cmath>

#include "s3o/core/error.h"

namespace s3o {

namespace {
bool finite(double x) { return std::isfinite(x); }
}  // namespace

void SkeletonUpdateOptions::Check() const {
  require(finite(part_margin) && part_margin >= 0, "skeleton part_margin must be 0 or more pixels");
  require(finite(part_cap_noise) && part_cap_noise > 0, "skeleton part_cap_noise must be positive");
  require(finite(growth_factor) && growth_factor > 1, "skeleton growth_factor must be above 1");
  require(growth_sections >= 1 && growth_sections <= 16,
          "skeleton growth_sections must be between 1 and 16");
  require(finite(merge_threshold) && merge_threshold > -1 && merge_threshold <= 1,
          "the merge threshold (t_o) must be in (-1, 1]");
  require(finite(min_motion) && min_motion >= 0, "skeleton min_motion must be 0 or more pixels");
  require(finite(motion_noise_factor) && motion_noise_factor >= 0,
          "skeleton motion_noise_factor must be 0 or more");
  require(finite(min_visible_weight) && min_visible_weight > 0,
          "skeleton min_visible_weight must be positive");
  require(finite(min_visible_fraction) && min_visible_fraction >= 0 && min_visible_fraction <= 1,
          "skeleton min_visible_fraction must be between 0 and 1");
  require(finite(merge_quantile) && merge_quantile >= 0 && merge_quantile < 1,
          "skeleton merge_quantile must be in [0, 1)");
  require(finite(leaf_tip_quantile) && leaf_tip_quantile >= 0 && leaf_tip_quantile < 1,
          "skeleton leaf_tip_quantile must be in [0, 1)");
  require(finite(length_step_limit) && length_step_limit > 0,
          "skeleton length_step_limit must be positive");
  require(finite(min_section_length) && min_section_length >= 0 && min_section_length < 0.5,
          "skeleton min_section_length must be in [0, 0.5)");
  require(min_evidence_frames >= 1, "skeleton min_evidence_frames must be at least 1");
  require(finite(length_threshold) && length_threshold > 0,
          "the length-variation threshold (t_d) must be positive");
  require(finite(length_group_fraction) && length_group_fraction > 0 && length_group_fraction <= 0.5,
          "skeleton length_group_fraction must be in (0, 0.5]");
  require(finite(length_core_weight) && length_core_weight >= 0 && length_core_weight <= 1,
          "skeleton length_core_weight must be between 0 and 1");
  require(min_group_vertices >= 1, "skeleton min_group_vertices must be at least 1");
  require(finite(min_projected_length) && min_projected_length >= 0,
          "skeleton min_projected_length must be 0 or more pixels");
  require(finite(joint_weight_threshold) && joint_weight_threshold > 0 && joint_weight_threshold <= 1,
          "the joint weight threshold (t_r) must be in (0, 1]");
  require(upsample_sections >= 1 && upsample_sections <= 16,
          "skeleton upsample_sections must be between 1 and 16");
  require(max_bones >= 1, "skeleton max_bones must be at least 1");
  skinning.Check();
  require(refit_iterations >= 0, "skeleton refit_iterations must be 0 or more");
  require(refit_max_vertices >= 1, "skeleton refit_max_vertices must be at least 1");
  visibility.Check();
  require(finite(joint_tolerance) && joint_tolerance >= 0, "skeleton joint_tolerance must be 0 or more");
  for (int f : debug_frames) require(f >= 0, "skeleton debug_frames must be frame indices");
}

SkeletonUpdateOptions SkeletonUpdateOptions::adapt_stage() const {
  SkeletonUpdateOptions o = *this;
  o.shift = o.grow = o.joints = true;
  o.merge = o.split = o.upsample = false;
  return o;
}

SkeletonUpdateOptions SkeletonUpdateOptions::upsample_stage() const {
  SkeletonUpdateOptions o = *this;
  o.shift = o.grow = o.merge = o.split = o.joints = false;
  o.upsample = true;
  return o;
}

SkeletonUpdateOptions SkeletonUpdateOptions::refine_stage() const {
  SkeletonUpdateOptions o = *this;
  o.shift = o.merge = o.split = o.joints = true;
  o.grow = o.upsample = false;
  return o;
}

}  // namespace s3o
