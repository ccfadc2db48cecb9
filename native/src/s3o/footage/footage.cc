#include "s3o/footage/footage.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <set>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/footage/mask_ops.h"

namespace fs = std::filesystem;

namespace s3o {

namespace {

// Pieces of a mask of at least this fraction of its area are kept with the largest one
// (clean_mask).
constexpr double kMinPiece = 0.02;

const std::set<std::string> kImageExtensions = {"jpg", "jpeg", "png", "bmp", "tif", "tiff", "webp"};
const std::set<std::string> kLossyExtensions = {"jpg", "jpeg", "webp"};

std::string frame_label(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%05d", index);
  return buf;
}

// The image files of a frame or mask folder; every file must be an image.
std::vector<std::string> image_files(const std::string& folder, const std::string& what) {
  std::vector<std::string> files = list_files(folder);
  std::vector<std::string> bad;
  for (const auto& f : files)
    if (!kImageExtensions.count(extension(f))) bad.push_back(fs::path(f).filename().string());
  if (!bad.empty())
    throw InputError("the " + what + " folder " + folder + " holds files that are not images (" +
                     bad.front() + (bad.size() > 1 ? " and " + std::to_string(bad.size() - 1) +
                                                         " more" : "") + ")");
  if (files.empty()) throw InputError("the " + what + " folder " + folder + " holds no images");
  return files;
}

// Reads every frame of a video; InputError when it is not a video or has no frames.
std::vector<cv::Mat> read_video(const std::string& path, const std::string& what,
                                std::optional<double>* fps, const Progress& progress) {
  if (!is_regular_file(path)) throw InputError("the " + what + " " + path + " does not exist");
  // FFmpeg only: the other backends (GStreamer) print noise and add nothing for files.
  cv::VideoCapture cap(path, cv::CAP_FFMPEG);
  if (!cap.isOpened())
    throw InputError(path + " is not a video that can be read (give a video file or a folder "
                            "of frames)");
  if (fps) {
    const double rate = cap.get(cv::CAP_PROP_FPS);
    if (rate > 0 && std::isfinite(rate)) *fps = rate;
  }
  const double expected = cap.get(cv::CAP_PROP_FRAME_COUNT);
  std::vector<cv::Mat> frames;
  cv::Mat frame;
  while (cap.read(frame)) {
    if (frame.empty()) break;
    frames.push_back(frame.clone());
    if (frames.size() % 10 == 0)
      progress.report("preprocess", expected > 0 ? 0.9 * frames.size() / expected : 0,
                      "reading " + what + " frame " + std::to_string(frames.size()));
  }
  if (frames.empty()) throw InputError("the video " + path + " holds no frames");
  return frames;
}

// Reads a mask image as 0/255: nonzero is foreground (a palette PNG's labels are colours,
// background black), except in lossy formats where > 127 is.
cv::Mat read_mask_image(const std::string& path) {
  cv::Mat raw = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (raw.empty()) throw InputError("the mask " + path + " cannot be read as an image");
  if (raw.depth() == CV_16U) raw.convertTo(raw, CV_8U, 1.0 / 257);
  if (raw.depth() != CV_8U) raw.convertTo(raw, CV_8U);
  cv::Mat gray;
  if (raw.channels() == 4) {
    std::vector<cv::Mat> ch;
    cv::split(raw, ch);
    double lo, hi;
    cv::minMaxLoc(ch[3], &lo, &hi);
    if (lo != hi) {
      gray = ch[3];  // an alpha matte
    } else {
      cv::max(ch[0], ch[1], gray);
      cv::max(gray, ch[2], gray);
    }
  } else if (raw.channels() == 3) {
    std::vector<cv::Mat> ch;
    cv::split(raw, ch);
    cv::max(ch[0], ch[1], gray);
    cv::max(gray, ch[2], gray);
  } else {
    gray = raw;
  }
  const double threshold = kLossyExtensions.count(extension(path)) ? 127 : 0;
  cv::Mat out;
  cv::threshold(gray, out, threshold, 255, cv::THRESH_BINARY);
  return out;
}

cv::Mat binarise_video_mask(const cv::Mat& frame) {
  cv::Mat gray;
  if (frame.channels() == 3) cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
  else gray = frame;
  cv::Mat out;
  cv::threshold(gray, out, 127, 255, cv::THRESH_BINARY);
  return out;
}

std::string size_text(const cv::Size& s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

}  // namespace

void FootageOptions::Check() const {
  require(!footage.empty(), "no footage was given (--footage: a video file or a folder of frames)");
  require(!masks.empty(), "no masks were given (--masks: a folder of mask images or a mask video)");
  require(working_size == 0 || (working_size >= 64 && working_size <= 8192),
          "the working size must be 0 (original) or between 64 and 8192 pixels, not " +
              std::to_string(working_size));
  require(subject_size >= 0 && subject_size <= 8192,
          "the subject size must be 0 (no rise) or at most 8192 pixels, not " +
              std::to_string(subject_size));
  require(!fps || (*fps > 0 && std::isfinite(*fps)),
          "the frame rate (--fps) must be a positive number");
  std::error_code ec;
  require(fs::exists(footage, ec), "the footage " + footage + " does not exist");
  require(fs::exists(masks, ec), "the masks " + masks + " do not exist");
}

void clean_mask(cv::Mat& mask) {
  CV_Assert(mask.type() == CV_8UC1);
  cv::Mat body = mask > 0;
  const double area = cv::countNonZero(body);
  // An occluder in front (a fence post, a tree) cuts the subject into pieces, all of them
  // the subject; specks are annotation noise. Every hole is filled.
  keep_pieces(body, cv::Mat(), kMinPiece * area, static_cast<double>(body.total()));
  mask = body;
}

std::string files_fingerprint(const std::string& path) {
  require(is_directory(path) || is_regular_file(path), path + " does not exist");
  std::ostringstream s;
  if (is_directory(path)) {
    for (const auto& f : list_files(path))
      s << fs::path(f).filename().string() << ':' << hash_file(f) << ';';
  } else {
    s << fs::path(path).filename().string() << ':' << hash_file(path) << ';';
  }
  return s.str();
}

std::string footage_fingerprint(const FootageOptions& options) {
  return "footage=" + files_fingerprint(options.footage) + "|masks=" + files_fingerprint(options.masks);
}

std::vector<double> subject_sizes(const std::vector<cv::Mat>& masks) {
  std::vector<double> out(masks.size());
  for (size_t t = 0; t < masks.size(); ++t) out[t] = std::sqrt(cv::countNonZero(masks[t]));
  return out;
}

double smaller_frames_size(std::vector<double> sizes) {
  sizes.erase(std::remove_if(sizes.begin(), sizes.end(), [](double s) { return !(s > 0); }),
              sizes.end());
  if (sizes.empty()) return 0;
  const auto k = sizes.begin() + static_cast<std::ptrdiff_t>(0.1 * (sizes.size() - 1));
  std::nth_element(sizes.begin(), k, sizes.end());
  return *k;
}

double working_scale(cv::Size original, const std::vector<double>& subject_sizes,
                     const FootageOptions& options) {
  const int long_side = std::max(original.width, original.height);
  double scale = (options.working_size == 0 || long_side <= options.working_size)
                     ? 1.0
                     : static_cast<double>(options.working_size) / long_side;
  // The smaller frames are where a small subject's detail is lost.
  const double smaller = smaller_frames_size(subject_sizes);
  if (options.subject_size > 0 && smaller > 0) scale = std::max(scale, options.subject_size / smaller);
  return std::min(scale, 1.0);
}

Footage load_footage(const FootageOptions& options, const Progress& progress) {
  options.Check();
  Footage out;
  progress.report("preprocess", 0, "reading footage " + options.footage);

  // Frames.
  std::vector<cv::Mat> frames;
  std::vector<std::string> frame_files;
  if (is_directory(options.footage)) {
    frame_files = image_files(options.footage, "frame");
    frames.resize(frame_files.size());
    std::mutex error_mutex;
    std::string error;
    cv::parallel_for_(cv::Range(0, static_cast<int>(frame_files.size())), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        frames[i] = cv::imread(frame_files[i], cv::IMREAD_COLOR);
        if (frames[i].empty()) {
          std::lock_guard<std::mutex> lock(error_mutex);
          if (error.empty()) error = "the frame " + frame_files[i] + " cannot be read as an image";
        }
      }
    });
    if (!error.empty()) throw InputError(error);
    for (const auto& f : frame_files) out.frame_names.push_back(fs::path(f).filename().string());
    out.fps = options.fps;
  } else {
    std::optional<double> video_fps;
    frames = read_video(options.footage, "footage", &video_fps, progress);
    out.fps = options.fps ? options.fps : video_fps;
    for (size_t i = 0; i < frames.size(); ++i) out.frame_names.push_back(frame_label(int(i)));
  }
  progress.check();
  out.original_size = frames[0].size();
  for (size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].size() != out.original_size)
      throw InputError("frame " + out.frame_names[i] + " is " + size_text(frames[i].size()) +
                       " but the first frame is " + size_text(out.original_size) +
                       "; all frames must have one size");
  }

  // Masks.
  std::vector<cv::Mat> masks;
  std::vector<std::string> mask_names;
  if (is_directory(options.masks)) {
    std::vector<std::string> files = image_files(options.masks, "mask");
    if (files.size() != frames.size())
      throw InputError("there are " + std::to_string(files.size()) + " masks in " + options.masks +
                       " but " + std::to_string(frames.size()) + " frames in " + options.footage +
                       "; give one mask per frame");
    masks.resize(files.size());
    std::mutex error_mutex;
    std::string error;
    cv::parallel_for_(cv::Range(0, static_cast<int>(files.size())), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        try {
          masks[i] = read_mask_image(files[i]);
        } catch (const InputError& e) {
          std::lock_guard<std::mutex> lock(error_mutex);
          if (error.empty()) error = e.what();
        }
      }
    });
    if (!error.empty()) throw InputError(error);
    for (const auto& f : files) mask_names.push_back(fs::path(f).filename().string());
  } else {
    std::vector<cv::Mat> video = read_video(options.masks, "mask video", nullptr, progress);
    if (video.size() != frames.size())
      throw InputError("the mask video " + options.masks + " has " + std::to_string(video.size()) +
                       " frames but the footage has " + std::to_string(frames.size()) +
                       "; give one mask per frame");
    for (size_t i = 0; i < video.size(); ++i) {
      masks.push_back(binarise_video_mask(video[i]));
      mask_names.push_back("mask video frame " + std::to_string(i));
    }
  }
  for (size_t i = 0; i < masks.size(); ++i) {
    if (masks[i].size() != out.original_size)
      throw InputError("the mask " + mask_names[i] + " is " + size_text(masks[i].size()) +
                       " but the frames are " + size_text(out.original_size) +
                       "; masks must have the frames' size");
  }
  progress.check();

  const std::vector<double> sizes = subject_sizes(masks);
  out.scale = working_scale(out.original_size, sizes, options);
  FootageOptions as_asked = options;
  as_asked.subject_size = 0;
  const bool raised = out.scale > working_scale(out.original_size, sizes, as_asked);
  out.working_size = cv::Size(
      std::max(1, static_cast<int>(std::lround(out.original_size.width * out.scale))),
      std::max(1, static_cast<int>(std::lround(out.original_size.height * out.scale))));
  // The scale that maps exactly: use the width's (rounding moves the height by < 0.5 px).
  out.scale = static_cast<double>(out.working_size.width) / out.original_size.width;

  const int T = static_cast<int>(frames.size());
  out.frames.resize(T);
  out.masks.resize(T);
  out.bboxes.resize(T);
  std::vector<int> empty(T, 0);
  cv::parallel_for_(cv::Range(0, T), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) {
      if (out.scale == 1.0) {
        out.frames[i] = frames[i];
        out.masks[i] = masks[i];
      } else {
        cv::resize(frames[i], out.frames[i], out.working_size, 0, 0, cv::INTER_AREA);
        cv::Mat soft;
        cv::resize(masks[i], soft, out.working_size, 0, 0, cv::INTER_AREA);
        out.masks[i] = soft >= 128;
      }
      clean_mask(out.masks[i]);
      out.bboxes[i] = cv::boundingRect(out.masks[i]);
      empty[i] = out.bboxes[i].area() == 0;
    }
  });
  for (int i = 0; i < T; ++i) {
    if (empty[i])
      throw InputError("the mask " + mask_names[i] + " (frame " + std::to_string(i) +
                       ") is empty: every frame needs the subject in its mask");
  }
  progress.report("preprocess", 1,
                  "read " + std::to_string(T) + " frames" +
                      (raised ? " at " + size_text(out.working_size) + ", raised from " +
                                    std::to_string(options.working_size) + " as the subject is under " +
                                    std::to_string(options.subject_size) + " pixels across"
                              : std::string()));
  return out;
}

}  // namespace s3o
