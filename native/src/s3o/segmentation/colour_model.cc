#include "s3o/segmentation/colour_model.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>

#include "s3o/footage/mask_ops.h"

namespace s3o {

namespace {

// Added to every covariance so a flat-coloured component stays invertible (GrabCut adds 0.01).
constexpr double kCovarianceFloor = 4.0;

}  // namespace

double ColourModel::log_likelihood(const cv::Vec3f& c) const {
  if (means.empty()) return -1e3;
  double best = -1e300;
  double terms[64];
  const int K = std::min(components(), 64);
  for (int k = 0; k < K; ++k) {
    const cv::Vec3d d(c[0] - means[k][0], c[1] - means[k][1], c[2] - means[k][2]);
    const cv::Matx33d& P = precisions[k];
    const double q = d[0] * (P(0, 0) * d[0] + P(0, 1) * d[1] + P(0, 2) * d[2]) +
                     d[1] * (P(1, 0) * d[0] + P(1, 1) * d[1] + P(1, 2) * d[2]) +
                     d[2] * (P(2, 0) * d[0] + P(2, 1) * d[1] + P(2, 2) * d[2]);
    terms[k] = log_weights[k] - 0.5 * q;
    best = std::max(best, terms[k]);
  }
  double sum = 0;
  for (int k = 0; k < K; ++k) sum += std::exp(terms[k] - best);
  return best + std::log(std::max(sum, 1e-300));
}

cv::Mat colour_samples(const cv::Mat& image, const cv::Mat& region, int max_samples) {
  CV_Assert(image.type() == CV_8UC3 && region.type() == CV_8UC1 && image.size() == region.size());
  const int n = cv::countNonZero(region);
  if (n == 0 || max_samples <= 0) return cv::Mat(0, 3, CV_32F);
  const int stride = std::max(1, (n + max_samples - 1) / max_samples);
  cv::Mat out(0, 3, CV_32F);
  out.reserve(std::min(n, max_samples) + 1);
  int i = 0;
  for (int y = 0; y < image.rows; ++y) {
    const cv::Vec3b* p = image.ptr<cv::Vec3b>(y);
    const uchar* m = region.ptr<uchar>(y);
    for (int x = 0; x < image.cols; ++x) {
      if (!m[x]) continue;
      if (i++ % stride) continue;
      const float row[3] = {float(p[x][0]), float(p[x][1]), float(p[x][2])};
      out.push_back(cv::Mat(1, 3, CV_32F, const_cast<float*>(row)));
    }
  }
  return out;
}

ColourModel fit_colour_model(const cv::Mat& samples, int components, uint64_t seed) {
  CV_Assert(samples.empty() || (samples.type() == CV_32F && samples.cols == 3));
  ColourModel model;
  const int n = samples.rows;
  const int K = std::min(components, n);
  if (K <= 0) return model;
  cv::Mat labels;
  if (K == 1) {
    labels = cv::Mat::zeros(n, 1, CV_32S);
  } else {
    // k-means++ draws from OpenCV's thread-local generator: seed it for a repeatable result.
    cv::theRNG() = cv::RNG(seed);
    cv::Mat centres;
    cv::kmeans(samples, K, labels, cv::TermCriteria(cv::TermCriteria::MAX_ITER, 10, 0), 1,
               cv::KMEANS_PP_CENTERS, centres);
  }
  std::vector<double> count(K, 0);
  std::vector<cv::Vec3d> sum(K, cv::Vec3d(0, 0, 0));
  std::vector<cv::Matx33d> outer(K, cv::Matx33d::zeros());
  for (int i = 0; i < n; ++i) {
    const int k = labels.at<int>(i);
    const float* s = samples.ptr<float>(i);
    const cv::Vec3d v(s[0], s[1], s[2]);
    count[k] += 1;
    sum[k] += v;
    outer[k] += v * v.t();
  }
  for (int k = 0; k < K; ++k) {
    if (count[k] < 1) continue;
    const cv::Vec3d mean = sum[k] * (1.0 / count[k]);
    cv::Matx33d cov = outer[k] * (1.0 / count[k]) - mean * mean.t();
    for (int j = 0; j < 3; ++j) cov(j, j) += kCovarianceFloor;
    const double det = cv::determinant(cov);
    if (!(det > 1e-12)) continue;
    model.means.push_back(mean);
    model.precisions.push_back(cov.inv());
    model.log_weights.push_back(std::log(count[k] / n) -
                                0.5 * std::log(det * std::pow(2 * M_PI, 3)));
  }
  return model;
}

ColourModel mix_colour_models(const ColourModel& a, const ColourModel& b, double weight) {
  if (a.empty() || weight <= 0) return b;
  if (b.empty() || weight >= 1) return a;
  ColourModel out;
  auto append = [&out](const ColourModel& m, double w) {
    for (int k = 0; k < m.components(); ++k) {
      out.means.push_back(m.means[k]);
      out.precisions.push_back(m.precisions[k]);
      out.log_weights.push_back(m.log_weights[k] + std::log(w));
    }
  };
  append(a, weight);
  append(b, 1 - weight);
  return out;
}

cv::Mat colour_log_odds(const cv::Mat& image, const cv::Rect& roi, const ColourModel& foreground,
                        const ColourModel& background, double limit) {
  CV_Assert(image.type() == CV_8UC3);
  cv::Mat out(roi.size(), CV_32F);
  const float lim = static_cast<float>(limit);
  cv::parallel_for_(cv::Range(0, roi.height), [&](const cv::Range& r) {
    for (int y = r.start; y < r.end; ++y) {
      const cv::Vec3b* p = image.ptr<cv::Vec3b>(roi.y + y) + roi.x;
      float* o = out.ptr<float>(y);
      for (int x = 0; x < roi.width; ++x) {
        const cv::Vec3f c(p[x][0], p[x][1], p[x][2]);
        const double v = foreground.log_likelihood(c) - background.log_likelihood(c);
        o[x] = std::max(-lim, std::min(lim, static_cast<float>(v)));
      }
    }
  });
  return out;
}

ColourModels fit_colour_models(const cv::Mat& image, const cv::Mat& mask, int components,
                               double ring, uint64_t seed) {
  constexpr int kSamples = 4000;
  ColourModels m;
  m.subject = fit_colour_model(colour_samples(image, eroded(mask, 1), kSamples), components, seed);
  cv::Mat outside = dilated(mask, 2) == 0;
  if (ring > 0) outside &= dilated(mask, std::max(1, static_cast<int>(std::lround(ring))));
  m.background = fit_colour_model(colour_samples(image, outside, kSamples), components, seed + 1);
  return m;
}

ColourModels mix_colour_models(const ColourModels& a, const ColourModels& b, double weight) {
  return {mix_colour_models(a.subject, b.subject, weight),
          mix_colour_models(a.background, b.background, weight)};
}

}  // namespace s3o
