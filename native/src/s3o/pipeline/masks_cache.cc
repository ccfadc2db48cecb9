#include "s3o/pipeline/masks_cache.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/footage/footage.h"
#include "s3o/pipeline/preprocess.h"

namespace fs = std::filesystem;

namespace s3o {

namespace {

// Bumped whenever the segmentation's output for the same settings changes.
constexpr int kMasksFormat = 1;
constexpr const char* kMeta = ".masks.json";  // hidden: mask readers skip it

// The entry is complete when S3O committed it and its record lists as many masks as it
// holds (a folder damaged since is made again).
bool complete(const std::string& entry) {
  if (!is_s3o_folder(entry) || !is_regular_file(entry + "/" + kMeta)) return false;
  try {
    const auto meta = nlohmann::json::parse(read_text(entry + "/" + kMeta));
    if (meta.value("format", 0) != kMasksFormat) return false;
    const int frames = meta.value("frames", -1);
    int pngs = 0;
    for (const auto& f : list_files(entry))
      if (extension(f) == "png") ++pngs;
    return frames > 0 && pngs == frames;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace

std::string box_masks_entry(const std::string& footage_path, const std::string& cache_dir,
                            const SegmentationOptions& options) {
  const std::string key = hash_string(std::to_string(kMasksFormat) + "|" +
                                      files_fingerprint(footage_path) + "|" +
                                      segmentation_fingerprint(options));
  return resolve_cache_dir(cache_dir) + "/masks-" + key;
}

BoxMasks ensure_box_masks(const std::string& footage_path, const std::string& cache_dir,
                          const SegmentationOptions& options, const Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  options.Check();
  BoxMasks out;
  out.folder = box_masks_entry(footage_path, cache_dir, options);
  if (complete(out.folder)) {
    const auto meta = nlohmann::json::parse(read_text(out.folder + "/" + kMeta));
    out.from_cache = true;
    out.frames = meta.value("frames", 0);
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    progress.report("masks", 1, "reused the cached masks");
    return out;
  }
  const MaskResult r = make_masks(footage_path, options, progress);
  const std::string dir = resolve_cache_dir(cache_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError("cannot create the cache folder " + dir + ": " + ec.message());
  nlohmann::json meta = {{"format", kMasksFormat},
                         {"frames", r.masks.size()},
                         {"footage", footage_path},
                         {"frame_names", r.frame_names},
                         {"settings", nlohmann::json::parse(segmentation_fingerprint(options))},
                         {"seconds", r.seconds}};
  write_mask_folder(out.folder, r.masks, meta.dump(1));
  out.frames = static_cast<int>(r.masks.size());
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

nlohmann::json write_box_masks(const std::string& footage_path, const std::string& out,
                               const SegmentationOptions& o, const Progress& progress) {
  const MaskResult r = make_masks(footage_path, o, progress);
  write_mask_folder(out, r.masks, segmentation_fingerprint(o));
  std::vector<double> area;
  for (const auto& m : r.masks)
    area.push_back(static_cast<double>(cv::countNonZero(m)) / std::max(1, m.cols * m.rows));
  return {{"masks", out},
          {"frames", r.masks.size()},
          {"original_size", {r.original_size.width, r.original_size.height}},
          {"working_size", {r.working_size.width, r.working_size.height}},
          {"box", {o.box_x0, o.box_y0, o.box_x1, o.box_y1}},
          {"box_frame", o.box_frame},
          {"area_fraction", area},
          {"seconds", r.seconds}};
}

}  // namespace s3o
