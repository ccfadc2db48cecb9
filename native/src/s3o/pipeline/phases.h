// The phases as functions (paper Algorithm 1): each runs what it needs of the phases
// before it (reusing their cached results), writes the bundle of its result into `out`,
// and leaves its own result in the cache for the phases after it.
//
//   run_coarse:  preprocess -> coarse shape (2D skeletons, canonical frame, lifted
//                skeleton, coarse mesh) -> coarse fit -> per-frame root poses
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "s3o/articulation/skinning.h"
#include "s3o/coarse/coarse_shape.h"
#include "s3o/core/progress.h"
#include "s3o/pipeline/model.h"
#include "s3o/pipeline/preprocess.h"

namespace s3o {

struct PhaseOptions {
  PreprocessOptions preprocess;  // footage, masks, working size, flow, cache folder, threads
  CoarseOptions coarse;          // 2D skeleton, canonical frame, lifting, coarse mesh
  SkinningOptions skinning;      // Gaussian bones
  std::string out;               // the bundle folder to write
  bool reuse_cache = true;       // false: recompute phase results even when cached
  bool debug_pictures = true;    // write debug/ pictures into the bundle

  void Check() const;            // throws InputError naming the setting at fault
};

struct PhaseResult {
  std::string bundle;            // the folder written
  nlohmann::json summary;        // figures of the run, for the CLI and the add-on
};

// The coarse phase; its bundle shows the coarse model posed in every frame with the best
// per-frame root pose it has, and `canonical_frame` in reconstruction.json.
PhaseResult run_coarse(const PhaseOptions& options, const Progress& progress = {});

// The settings of a run as recorded in the bundle (and keying the cache).
nlohmann::json phase_settings(const PhaseOptions& options);

// The coarse model of preprocessed footage, from the cache when it holds one for these
// inputs, settings and this build of the library. `entry` receives the cache folder.
ArticulatedModel coarse_model(const Preprocessed& pre, const PhaseOptions& options,
                              const Progress& progress, std::string* entry = nullptr,
                              bool* from_cache = nullptr);

// Moves the root of `pose` (depth, then image-plane translation) so that the model's
// silhouette in `mask`'s frame has the mask's area and centroid. Returns the new pose;
// `pose` itself when the model or the mask is empty.
FramePose align_root_to_mask(const ArticulatedModel& model, const FramePose& pose,
                             const cv::Mat& mask);

}  // namespace s3o
