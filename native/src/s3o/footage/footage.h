// Footage: the input frames and masks, read, paired, cleaned and brought to the working
// resolution, with the map back to the original pixels.
//
// Coordinates everywhere are continuous pixels with (0, 0) the top-left corner of the
// frame (a pixel's centre is at +0.5), as in the bundle. So a point maps between the
// working and the original frame by one scale: original = working / scale.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "s3o/core/progress.h"

namespace s3o {

struct FootageOptions {
  // A video file (mp4, mov, avi, mkv, ...) or a folder of frames (jpg, png).
  std::string footage;
  // A folder of mask images (nonzero = foreground) or a mask video (> 127 = foreground).
  std::string masks;
  // Long side of the working resolution in pixels; 0 keeps the original size.
  int working_size = 480;
  // Where the subject is small in the frame, the working resolution rises above working_size
  // (never above the original) until the subject measures at least this many working pixels
  // across (the square root of its mask's area) in nine frames of ten; 0 turns the rise off.
  // The pipeline's settings in pixels are tuned at 480 on subjects 58-141 pixels across in
  // their smaller frames; a dog that runs off into the distance (DAVIS libby) is 41.
  int subject_size = 55;
  // Frame rate of a frame folder (a video's own rate wins when this is unset).
  std::optional<double> fps;

  void Check() const;  // throws InputError naming the setting at fault
};

struct Footage {
  cv::Size original_size;            // pixels of the input frames
  cv::Size working_size;             // pixels of everything internal
  double scale = 1.0;                // working = original * scale
  std::optional<double> fps;         // frames per second where known
  std::vector<std::string> frame_names;  // one per frame ("00000.jpg", or "frame_00000")
  std::vector<cv::Mat> frames;       // T x CV_8UC3 (BGR), working size
  std::vector<cv::Mat> masks;        // T x CV_8UC1 (0 or 255), cleaned, working size
  std::vector<cv::Rect> bboxes;      // T bounding boxes of the masks, working pixels

  int num_frames() const { return static_cast<int>(frames.size()); }
};

// The subject's size in each mask (T): pixels across, the square root of its area.
std::vector<double> subject_sizes(const std::vector<cv::Mat>& masks);

// The subject's size in its smaller frames, as FootageOptions::subject_size measures it: the
// tenth percentile of sizes[t] (pixels across per frame, frames of 0 left out; 0 when all are).
double smaller_frames_size(std::vector<double> sizes);

// The working scale (working = original * scale) of frames of `original` size whose subject
// measures subject_sizes[t] original pixels across in frame t (the square root of its mask's
// area; frames of 0 are left out): working_size's, raised as FootageOptions::subject_size
// says, and at most 1 (never upscaled).
double working_scale(cv::Size original, const std::vector<double>& subject_sizes,
                     const FootageOptions& options);

// Reads frames and masks, pairs them by order, cleans each mask (specks dropped,
// holes filled) and resizes both to the working resolution.
// Throws InputError for a missing or unreadable file, a file that is not a video, no
// frames, masks fewer or more than the frames, masks of another size, an empty mask
// (naming the frame), or a mask folder with files that are not images.
Footage load_footage(const FootageOptions& options, const Progress& progress = {});

// Cleans one binary mask in place: keeps the largest 8-connected component and every
// piece of at least 2% of the area (the subject cut by an occluder in front of it), and
// fills the holes. `mask` is CV_8UC1 with nonzero = foreground; the result is 0/255.
void clean_mask(cv::Mat& mask);

// The description of the files at `path` (a folder's files, or one file) for cache keys:
// each file's name and a hash of its bytes, so the same files give the same text whatever
// their times. InputError when `path` does not exist.
std::string files_fingerprint(const std::string& path);

// files_fingerprint of the footage and of the masks.
std::string footage_fingerprint(const FootageOptions& options);

}  // namespace s3o
