// Helpers for the unit tests only (header-only, so it never enters the library).
#pragma once

#include <unistd.h>

#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "s3o/core/progress.h"

namespace s3o::testing {

// One progress report, as a recording Progress keeps it.
struct Report {
  std::string phase;
  double fraction;
  std::string message;
};

// A Progress that appends every report to `out`.
inline Progress recording(std::vector<Report>* out, std::shared_ptr<CancelToken> token = nullptr) {
  return Progress([out](const std::string& p, double f, const std::string& m) { out->push_back({p, f, m}); },
                  std::move(token));
}

// A fresh temporary folder removed when the object goes away.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = (std::filesystem::temp_directory_path() /
             ("s3o-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++)))
                .string();
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// A smooth random texture (BGR) that optical flow can track.
inline cv::Mat texture(cv::Size size, unsigned seed) {
  std::mt19937 rng(seed);
  cv::Mat small(size.height / 8 + 2, size.width / 8 + 2, CV_8UC3);
  for (int y = 0; y < small.rows; ++y)
    for (int x = 0; x < small.cols; ++x)
      small.at<cv::Vec3b>(y, x) = cv::Vec3b(rng() % 256, rng() % 256, rng() % 256);
  cv::Mat big;
  cv::resize(small, big, cv::Size(small.cols * 8, small.rows * 8), 0, 0, cv::INTER_CUBIC);
  return big(cv::Rect(0, 0, size.width, size.height)).clone();
}

// Writes a synthetic clip: a textured disc moving right by `speed` pixels per frame over
// a static textured background. frames/%05d.png and masks/%05d.png under `dir`.
inline void write_moving_disc(const std::string& dir, int frames, cv::Size size, int speed = 2,
                              const std::string& ext = "png") {
  std::filesystem::create_directories(dir + "/frames");
  std::filesystem::create_directories(dir + "/masks");
  const cv::Mat background = texture(size, 1);
  const cv::Mat disc_texture = texture(cv::Size(size.width * 2, size.height), 2);
  const int r = size.height / 4;
  for (int t = 0; t < frames; ++t) {
    const cv::Point c(size.width / 3 + speed * t, size.height / 2);
    cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
    cv::circle(mask, c, r, 255, cv::FILLED);
    cv::Mat frame = background.clone();
    // The disc's texture moves with it.
    cv::Mat moved = disc_texture(cv::Rect(size.width / 2 - speed * t, 0, size.width, size.height));
    moved.copyTo(frame, mask);
    char name[32];
    std::snprintf(name, sizeof name, "/%05d.", t);
    cv::imwrite(dir + "/frames" + name + ext, frame);
    cv::imwrite(dir + "/masks" + name + "png", mask);
  }
}

}  // namespace s3o::testing
