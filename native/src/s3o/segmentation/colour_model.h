// Colour models of subject and background: Gaussian mixtures over BGR colours, as GrabCut's
// (Rother et al. 2004), fitted by k-means and one moment-matching step per component.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace s3o {

struct ColourModel {
  std::vector<cv::Vec3d> means;         // K component means (BGR, 0..255)
  std::vector<cv::Matx33d> precisions;  // K inverse covariances
  std::vector<double> log_weights;      // K: log(weight) - 0.5 log det(2 pi covariance)

  int components() const { return static_cast<int>(means.size()); }
  bool empty() const { return means.empty(); }
  // log p(colour), a natural logarithm.
  double log_likelihood(const cv::Vec3f& colour) const;
};

// Up to `max_samples` colours of `image` (CV_8UC3) where `region` (CV_8UC1) is nonzero, as
// an N x 3 CV_32F matrix, taken on a regular stride so the choice is deterministic.
cv::Mat colour_samples(const cv::Mat& image, const cv::Mat& region, int max_samples);

// Fits a `components`-Gaussian mixture to N x 3 CV_32F samples. Deterministic for a given
// `seed` (k-means++ draws from cv::theRNG(), seeded here). Fewer samples than components
// give fewer components; no samples give an empty model.
ColourModel fit_colour_model(const cv::Mat& samples, int components, uint64_t seed);

// The mixture `weight` * a + (1 - weight) * b (its components are both models' components).
ColourModel mix_colour_models(const ColourModel& a, const ColourModel& b, double weight);

// log p_foreground - log p_background of every pixel of `image` inside `roi` (CV_32F of
// the roi's size), clamped to [-limit, limit] so one odd colour cannot outvote the rest.
cv::Mat colour_log_odds(const cv::Mat& image, const cv::Rect& roi, const ColourModel& foreground,
                        const ColourModel& background, double limit);

// A colour model of the subject and one of the background.
struct ColourModels {
  ColourModel subject, background;
};

// Fits both on `image` (CV_8UC3) labelled by `mask` (CV_8UC1): the subject's from the mask
// eroded by a pixel, the background's from outside the mask grown by two pixels (within a
// ring `ring` pixels wide when ring > 0, else the whole frame), so that mixed outline
// pixels train neither.
ColourModels fit_colour_models(const cv::Mat& image, const cv::Mat& mask, int components,
                               double ring, uint64_t seed);

// weight * a + (1 - weight) * b, per class.
ColourModels mix_colour_models(const ColourModels& a, const ColourModels& b, double weight);

}  // namespace s3o
