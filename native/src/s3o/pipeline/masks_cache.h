// Masks from a box (issue 8) for the phases: when the user gives a box instead of
// `--masks`, the masks are made by segmentation (segmentation/segmentation.h) and cached,
// so a second phase on the same footage and box reads them instead of making them again.
//
// The entry is `<cache>/masks-<key>/%05d.png` (0/255, original size), key = hash of the
// footage's files and segmentation_fingerprint, written atomically (core/files.h), so it
// serves as the `--masks` folder of load_footage and keys the preprocess cache in turn.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "s3o/core/progress.h"
#include "s3o/segmentation/segmentation.h"

namespace s3o {

struct BoxMasks {
  std::string folder;       // the cache entry: a mask folder for FootageOptions::masks
  bool from_cache = false;  // true when the entry existed and was reused
  int frames = 0;
  double seconds = 0;       // wall time of this call
};

// The cache entry of masks for `footage_path` (a video or a frame folder) and these
// segmentation settings, under `cache_dir` (resolve_cache_dir: empty = the default).
std::string box_masks_entry(const std::string& footage_path, const std::string& cache_dir,
                            const SegmentationOptions& options);

// Makes the masks of `footage_path` from the box of `options` (make_masks) and writes them
// into box_masks_entry, or reuses that entry when it is complete. Reports phase "masks";
// cancel leaves no entry behind. InputError for a box outside the frame, on a frame that
// does not exist, covering nothing, or on which nothing stands out.
BoxMasks ensure_box_masks(const std::string& footage_path, const std::string& cache_dir,
                          const SegmentationOptions& options, const Progress& progress = {});

// Makes the masks of `footage_path` (make_masks) and writes them as the mask folder `out`
// (write_mask_folder). Returns the figures for people and --json: masks (the folder), frames,
// original_size, working_size, box, box_frame, area_fraction (per frame), seconds.
nlohmann::json write_box_masks(const std::string& footage_path, const std::string& out,
                               const SegmentationOptions& options, const Progress& progress = {});

}  // namespace s3o
