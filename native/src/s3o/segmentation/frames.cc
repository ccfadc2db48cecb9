#include "s3o/segmentation/frames.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <set>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "s3o/core/error.h"
#include "s3o/core/files.h"

namespace fs = std::filesystem;

namespace s3o {

namespace {

// The extensions `load_footage` takes as images (footage.cc), so both read the same files.
const std::set<std::string> kImageExtensions = {"jpg", "jpeg", "png", "bmp", "tif", "tiff", "webp"};

std::string size_text(const cv::Size& s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

std::string frame_label(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%05d", index);
  return buf;
}

}  // namespace

cv::Size working_geometry(cv::Size original, int working_size, double* scale) {
  const int long_side = std::max(original.width, original.height);
  double s = (working_size <= 0 || long_side <= working_size)
                 ? 1.0
                 : static_cast<double>(working_size) / long_side;
  const cv::Size size(std::max(1, static_cast<int>(std::lround(original.width * s))),
                      std::max(1, static_cast<int>(std::lround(original.height * s))));
  // The scale that maps exactly: the width's (rounding moves the height by < 0.5 px).
  if (scale) *scale = original.width > 0 ? static_cast<double>(size.width) / original.width : 1.0;
  return size;
}

FrameSequence read_frames(const std::string& path, int working_size, std::optional<double> fps,
                          const Progress& progress) {
  require(!path.empty(), "no footage was given (--footage: a video file or a folder of frames)");
  require(working_size == 0 || (working_size >= 64 && working_size <= 8192),
          "the working size must be 0 (original) or between 64 and 8192 pixels, not " +
              std::to_string(working_size));
  require(!fps || (*fps > 0 && std::isfinite(*fps)),
          "the frame rate (--fps) must be a positive number");
  std::error_code ec;
  require(fs::exists(path, ec), "the footage " + path + " does not exist");
  progress.report("masks", 0, "reading footage " + path);

  FrameSequence out;
  out.fps = fps;
  // Resizes one original frame; the first one fixes the sizes.
  auto fit = [&out](const cv::Mat& frame) {
    cv::Mat small;
    if (out.scale == 1.0) small = frame;
    else cv::resize(frame, small, out.working_size, 0, 0, cv::INTER_AREA);
    return small;
  };

  if (is_directory(path)) {
    std::vector<std::string> files = list_files(path);
    std::vector<std::string> bad;
    for (const auto& f : files)
      if (!kImageExtensions.count(extension(f))) bad.push_back(fs::path(f).filename().string());
    if (!bad.empty())
      throw InputError("the frame folder " + path + " holds files that are not images (" +
                       bad.front() +
                       (bad.size() > 1 ? " and " + std::to_string(bad.size() - 1) + " more" : "") +
                       ")");
    if (files.empty()) throw InputError("the frame folder " + path + " holds no images");
    for (const auto& f : files) out.frame_names.push_back(fs::path(f).filename().string());
    const int T = static_cast<int>(files.size());
    const cv::Mat first = cv::imread(files[0], cv::IMREAD_COLOR);
    if (first.empty()) throw InputError("the frame " + files[0] + " cannot be read as an image");
    out.original_size = first.size();
    out.working_size = working_geometry(out.original_size, working_size, &out.scale);
    out.frames.resize(T);
    out.frames[0] = fit(first);
    std::mutex error_mutex;
    std::string error;
    // Frames are resized as they are read, so only the working copies stay in memory.
    cv::parallel_for_(cv::Range(1, T), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        {
          std::lock_guard<std::mutex> lock(error_mutex);
          if (!error.empty() || progress.cancelled()) return;
        }
        const cv::Mat frame = cv::imread(files[i], cv::IMREAD_COLOR);
        std::string problem;
        if (frame.empty()) problem = "the frame " + files[i] + " cannot be read as an image";
        else if (frame.size() != out.original_size)
          problem = "frame " + out.frame_names[i] + " is " + size_text(frame.size()) +
                    " but the first frame is " + size_text(out.original_size) +
                    "; all frames must have one size";
        if (!problem.empty()) {
          std::lock_guard<std::mutex> lock(error_mutex);
          if (error.empty()) error = problem;
          return;
        }
        out.frames[i] = fit(frame);
      }
    });
    progress.check();
    if (!error.empty()) throw InputError(error);
  } else {
    if (!is_regular_file(path)) throw InputError("the footage " + path + " does not exist");
    // FFmpeg only, as load_footage: the other backends print noise and add nothing for files.
    cv::VideoCapture cap(path, cv::CAP_FFMPEG);
    if (!cap.isOpened())
      throw InputError(path + " is not a video that can be read (give a video file or a folder "
                              "of frames)");
    const double rate = cap.get(cv::CAP_PROP_FPS);
    if (!out.fps && rate > 0 && std::isfinite(rate)) out.fps = rate;
    const double expected = cap.get(cv::CAP_PROP_FRAME_COUNT);
    cv::Mat frame;
    while (cap.read(frame)) {
      if (frame.empty()) break;
      if (out.frames.empty()) {
        out.original_size = frame.size();
        out.working_size = working_geometry(out.original_size, working_size, &out.scale);
      } else if (frame.size() != out.original_size) {
        throw InputError("frame " + frame_label(out.num_frames()) + " of " + path + " is " +
                         size_text(frame.size()) + " but the first frame is " +
                         size_text(out.original_size) + "; all frames must have one size");
      }
      out.frames.push_back(fit(frame).clone());
      out.frame_names.push_back(frame_label(out.num_frames() - 1));
      if (out.frames.size() % 10 == 0)
        progress.report("masks", expected > 0 ? 0.05 * out.frames.size() / expected : 0,
                        "reading frame " + std::to_string(out.frames.size()));
    }
    if (out.frames.empty()) throw InputError("the video " + path + " holds no frames");
  }
  progress.report("masks", 0.05, "read " + std::to_string(out.num_frames()) + " frames");
  return out;
}

}  // namespace s3o
