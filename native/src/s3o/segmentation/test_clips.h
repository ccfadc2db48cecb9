// Synthetic clips for the segmentation tests (header-only, tests only): a textured subject
// moving over a textured background that pans, with the true mask of every frame.
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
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
// a cool-coloured textured background panning left by one pixel a frame. On frames
// `hidden_from` to `hidden_to` (inclusive; none by default) the subject is out of sight, as
// if behind a background-coloured occluder: those frames show the background alone, their
// true masks are empty. `pan`: pixels a frame the background pans left (0: a still camera).
// `camouflage`: the subject's texture tinted as the background's, so colour tells nothing.
// `grow`: the subject's outline grows by this fraction of its size by the last frame (it
// comes nearer, or shows more of itself), new parts of its texture coming into view.
inline SyntheticClip moving_subject(int frames, cv::Size size, double speed = 2.0,
                                    int hidden_from = -1, int hidden_to = -2, int pan = 1,
                                    bool camouflage = false, double grow = 0) {
  SyntheticClip clip;
  const cv::Mat wide = texture(cv::Size(size.width + pan * frames + 16, size.height), 11);
  const cv::Mat skin = texture(cv::Size(size.width * 2, size.height * 2), 12);
  // Tints: the subject's texture warm (red-yellow), the background's cool (blue-green),
  // overlapping a little so colour alone is not enough.
  cv::Mat background, subject;
  wide.convertTo(background, CV_32FC3);
  skin.convertTo(subject, CV_32FC3);
  cv::multiply(background, cv::Scalar(0.9, 0.8, 0.5), background);
  cv::add(background, cv::Scalar(40, 30, 10), background);
  if (camouflage) {
    cv::multiply(subject, cv::Scalar(0.9, 0.8, 0.5), subject);
    cv::add(subject, cv::Scalar(40, 30, 10), subject);
  } else {
    cv::multiply(subject, cv::Scalar(0.4, 0.7, 0.9), subject);
    cv::add(subject, cv::Scalar(10, 40, 60), subject);
  }
  background.convertTo(background, CV_8UC3);
  subject.convertTo(subject, CV_8UC3);
  for (int t = 0; t < frames; ++t) {
    const double scale = 1 + grow * t / std::max(1, frames - 1);
    const double rx = size.width * 0.16 * scale, ry = size.height * 0.14 * scale;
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
    cv::Mat frame = background(cv::Rect(pan * t, 0, size.width, size.height)).clone();
    if (t >= hidden_from && t <= hidden_to) mask.setTo(0);
    subject(cv::Rect(size.width / 2 - dx, size.height / 2 - dy, size.width, size.height)).copyTo(frame, mask);
    clip.frames.push_back(frame);
    clip.masks.push_back(mask);
  }
  return clip;
}

// moving_subject passing behind a grey post (columns `post_x` to `post_x + post_width - 1`
// of every frame) that hides the subject's part behind it: the true masks leave it out.
inline SyntheticClip behind_a_post(int frames, cv::Size size, double speed, int post_x, int post_width) {
  SyntheticClip clip = moving_subject(frames, size, speed);
  const cv::Rect post = cv::Rect(post_x, 0, post_width, size.height) & cv::Rect(0, 0, size.width, size.height);
  for (int t = 0; t < frames; ++t) {
    clip.frames[t](post).setTo(cv::Scalar(128, 128, 128));
    clip.masks[t](post).setTo(0);
  }
  return clip;
}

// One still frame (twice, so there is a neighbour) of a subject before a horizon: ground
// and sky of many colours (cells of random tints) and, across the whole width behind the
// subject's upper part, a hedge whose colours are close to the subject's own (as the dark
// trees behind a rider are to the rider). A box around the subject holds much hedge,
// while the whole frame's background is mostly ground and sky.
inline SyntheticClip subject_before_hedge(cv::Size size = cv::Size(320, 200)) {
  SyntheticClip clip;
  cv::Mat ground, sky, hedge, body;
  texture(size, 21).convertTo(ground, CV_32FC3);
  texture(size, 22).convertTo(sky, CV_32FC3);
  texture(size, 23).convertTo(hedge, CV_32FC3);
  texture(size, 24).convertTo(body, CV_32FC3);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> tint(20.f, 230.f);
  const int cell = std::max(8, size.width / 16);
  for (int y = 0; y < size.height; y += cell)
    for (int x = 0; x < size.width; x += cell) {
      const cv::Rect r = cv::Rect(x, y, cell, cell) & cv::Rect(0, 0, size.width, size.height);
      const cv::Scalar g(tint(rng), tint(rng), tint(rng)), k(tint(rng), tint(rng), tint(rng));
      cv::Mat gr = ground(r), sr = sky(r);
      cv::multiply(gr, cv::Scalar(0.15, 0.15, 0.15), gr);
      cv::add(gr, g * 0.85, gr);
      cv::multiply(sr, cv::Scalar(0.15, 0.15, 0.15), sr);
      cv::add(sr, k * 0.85, sr);
    }
  cv::multiply(hedge, cv::Scalar(0.2, 0.3, 0.5), hedge);
  cv::add(hedge, cv::Scalar(25, 60, 130), hedge);
  cv::multiply(body, cv::Scalar(0.2, 0.3, 0.5), body);
  cv::add(body, cv::Scalar(30, 70, 150), body);
  const int hedge_top = size.height * 25 / 100, hedge_bottom = size.height * 45 / 100;
  cv::Mat frame(size, CV_32FC3);
  ground.copyTo(frame);
  sky.rowRange(0, hedge_top).copyTo(frame.rowRange(0, hedge_top));
  hedge.rowRange(hedge_top, hedge_bottom).copyTo(frame.rowRange(hedge_top, hedge_bottom));
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
  const cv::Point c(size.width / 2, size.height * 55 / 100);
  cv::ellipse(mask, c, cv::Size(size.width / 7, size.height / 5), 0, 0, 360, 255, cv::FILLED);
  cv::rectangle(mask, cv::Rect(c.x - size.width / 20, size.height * 20 / 100, size.width / 10,
                               size.height * 20 / 100), 255, cv::FILLED);
  body.copyTo(frame, mask);
  frame.convertTo(frame, CV_8UC3);
  for (int t = 0; t < 2; ++t) {
    clip.frames.push_back(frame.clone());
    clip.masks.push_back(mask.clone());
  }
  return clip;
}

inline double iou(const cv::Mat& a, const cv::Mat& b) {
  const double u = cv::countNonZero((a > 0) | (b > 0));
  return u > 0 ? cv::countNonZero((a > 0) & (b > 0)) / u : 1.0;
}

}  // namespace s3o::testing
