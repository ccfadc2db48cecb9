// Synthetic clips for the segmentation tests (header-only, tests only): a textured subject
// moving over a textured background that pans, with the true mask of every frame.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "s3o/core/testing.h"

namespace s3o::testing {

struct SyntheticClip {
  std::vector<cv::Mat> frames;  // CV_8UC3
  std::vector<cv::Mat> masks;   // CV_8UC1 0/255, the truth
};

// `frames` frames of `size`: a body (an ellipse with a head and a tail, so not convex)
// textured in warm colours moving right by `speed` pixels a frame and down by half a pixel
// (speed * frames must stay below half the width), over
// a cool-coloured textured background panning left by one pixel a frame.
inline SyntheticClip moving_subject(int frames, cv::Size size, double speed = 2.0) {
  SyntheticClip clip;
  const cv::Mat wide = texture(cv::Size(size.width + frames + 16, size.height), 11);
  const cv::Mat skin = texture(cv::Size(size.width * 2, size.height * 2), 12);
  // Tints: the subject's texture warm (red-yellow), the background's cool (blue-green),
  // overlapping a little so colour alone is not enough.
  cv::Mat background, subject;
  wide.convertTo(background, CV_32FC3);
  skin.convertTo(subject, CV_32FC3);
  cv::multiply(background, cv::Scalar(0.9, 0.8, 0.5), background);
  cv::add(background, cv::Scalar(40, 30, 10), background);
  cv::multiply(subject, cv::Scalar(0.4, 0.7, 0.9), subject);
  cv::add(subject, cv::Scalar(10, 40, 60), subject);
  background.convertTo(background, CV_8UC3);
  subject.convertTo(subject, CV_8UC3);
  const double rx = size.width * 0.16, ry = size.height * 0.14;
  for (int t = 0; t < frames; ++t) {
    // Whole-pixel motion, so the subject's texture moves exactly with its outline.
    const int dx = static_cast<int>(std::lround(speed * t)), dy = t / 2;
    const cv::Point2d c(size.width * 0.3 + dx, size.height * 0.4 + dy);
    cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
    const int shift = 4;  // sub-pixel drawing
    auto P = [&](double x, double y) {
      return cv::Point(static_cast<int>(std::lround(x * (1 << shift))), static_cast<int>(std::lround(y * (1 << shift))));
    };
    auto S = [&](double a, double b) {
      return cv::Size(static_cast<int>(std::lround(a * (1 << shift))), static_cast<int>(std::lround(b * (1 << shift))));
    };
    cv::ellipse(mask, P(c.x, c.y), S(rx, ry), 0, 0, 360, 255, cv::FILLED, cv::LINE_8, shift);
    cv::circle(mask, P(c.x + rx * 1.05, c.y - ry * 0.8), static_cast<int>(std::lround(ry * 0.6 * (1 << shift))), 255,
               cv::FILLED, cv::LINE_8, shift);
    cv::ellipse(mask, P(c.x - rx * 1.1, c.y + ry * 0.2), S(rx * 0.45, ry * 0.22), 20, 0, 360, 255,
                cv::FILLED, cv::LINE_8, shift);
    cv::Mat frame = background(cv::Rect(t, 0, size.width, size.height)).clone();
    subject(cv::Rect(size.width / 2 - dx, size.height / 2 - dy, size.width, size.height)).copyTo(frame, mask);
    clip.frames.push_back(frame);
    clip.masks.push_back(mask);
  }
  return clip;
}

inline double iou(const cv::Mat& a, const cv::Mat& b) {
  const double u = cv::countNonZero((a > 0) | (b > 0));
  return u > 0 ? cv::countNonZero((a > 0) & (b > 0)) / u : 1.0;
}

}  // namespace s3o::testing
