// Frames alone (no masks) at the working resolution: what segmentation reads when the
// user has no masks yet. Same files, same order, same working size and scale as
// `load_footage` (footage/footage.h), so masks made from these frames pair with its frames.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "s3o/core/progress.h"

namespace s3o {

struct FrameSequence {
  cv::Size original_size;                // pixels of the input frames
  cv::Size working_size;                 // pixels of `frames`
  double scale = 1.0;                    // working = original * scale
  std::optional<double> fps;             // frames per second where known
  std::vector<std::string> frame_names;  // "00000.jpg" of a folder, "frame_00000" of a video
  std::vector<cv::Mat> frames;           // T x CV_8UC3 (BGR), working size

  int num_frames() const { return static_cast<int>(frames.size()); }
};

// The working size `load_footage` uses for frames of `original`: the long side at most
// `working_size` (0 = original), never upscaled; `scale` = working width / original width.
cv::Size working_geometry(cv::Size original, int working_size, double* scale);

// Reads a video file (OpenCV's FFmpeg backend) or a folder of images, in name order, and
// resizes each frame to the working size as it goes. Throws InputError for a missing
// path, a file that is not a video, a video or folder with no frames, a folder holding
// files that are not images, a frame that cannot be read, frames of different sizes.
FrameSequence read_frames(const std::string& path, int working_size = 480,
                          std::optional<double> fps = {}, const Progress& progress = {});

}  // namespace s3o
