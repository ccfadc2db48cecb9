#include "s3o/segmentation/recovery.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "s3o/footage/mask_ops.h"
#include "s3o/segmentation/graph_cut.h"
#include "s3o/segmentation/motion_cue.h"

namespace s3o {

namespace {

double masked_sum(const cv::Mat& values, const cv::Mat& mask) {
  cv::Mat v = cv::Mat::zeros(values.size(), CV_32F);
  values.copyTo(v, mask);
  return cv::sum(v)[0];
}

// Every pixel's log-odds of being the subject: the marked frame's colours and the motion
// against the background.
cv::Mat subject_evidence(const cv::Mat& image, const cv::Mat& pull, const cv::Mat& mask,
                         const ColourModels& key, double reference_area, const RedetectOptions& o) {
  const cv::Rect all(0, 0, image.cols, image.rows);
  cv::Mat score = o.colour_weight *
                  colour_log_odds(image, all, key.subject, key.background, o.colour_limit);
  score += o.bias;

  // Motion against the background, in units of the background's own residual; the
  // propagated mask (perhaps stuck on an occluder) is left out of the background's fit.
  if (o.motion_weight > 0) {
    const int r = std::max(2, static_cast<int>(std::lround(0.1 * std::sqrt(reference_area))));
    const cv::Mat background = ~dilated(mask, r);
    const cv::Mat residual = background_motion_residual(pull, background);
    if (!residual.empty()) {
      std::vector<float> v;
      for (int y = 0; y < residual.rows; y += 3)
        for (int x = 0; x < residual.cols; x += 3)
          if (background.at<uchar>(y, x)) v.push_back(residual.at<float>(y, x));
      double noise = 1;
      if (!v.empty()) {
        std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
        noise = std::max(1.0, 2.0 * v[v.size() / 2]);
      }
      // One-sided as on the marked frame: moving against the background says subject
      // (up to +4), moving with it only weakly background (down to -2).
      cv::Mat motion = (residual - noise) * (1.0 / noise);
      cv::max(motion, -2.0, motion);
      cv::min(motion, 4.0, motion);
      score += o.motion_weight * motion;
    }
  }
  return score;
}

// The evidence cut by the graph cut inside `region` (empty = the whole frame).
cv::Mat cut_in_region(const cv::Mat& image, const cv::Mat& score, const cv::Rect& region,
                      double smoothness) {
  cv::Mat fixed = cv::Mat::zeros(image.size(), CV_8UC1);
  if (region.area() > 0) {
    fixed.setTo(kCutBackground);
    fixed(region & cv::Rect(0, 0, image.cols, image.rows)).setTo(kCutFree);
  }
  return graph_cut(image, score, fixed, smoothness);
}

}  // namespace

cv::Mat redetect_subject(const cv::Mat& image, const cv::Mat& pull, const cv::Mat& mask,
                         const ColourModels& key, double reference_area,
                         const RedetectOptions& o, const cv::Rect& region) {
  CV_Assert(image.type() == CV_8UC3 && pull.type() == CV_32FC2 && mask.type() == CV_8UC1);
  CV_Assert(image.size() == pull.size() && image.size() == mask.size());
  if (key.subject.empty() || key.background.empty() || reference_area < 1) return cv::Mat();
  const cv::Mat score = subject_evidence(image, pull, mask, key, reference_area, o);
  const cv::Mat cut = cut_in_region(image, score, region, o.smoothness);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(cut, labels, stats, centroids, 8, CV_32S);
  std::vector<double> evidence(n, 0.0);
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const float* s = score.ptr<float>(y);
    for (int x = 0; x < labels.cols; ++x)
      if (l[x] > 0) evidence[l[x]] += s[x];
  }
  int best = 0;
  for (int i = 1; i < n; ++i) {
    const double area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area < o.min_area * reference_area || area > o.max_area * reference_area) continue;
    if (evidence[i] > 0 && (best == 0 || evidence[i] > evidence[best])) best = i;
  }
  if (best == 0) return cv::Mat();
  cv::Mat found = labels == best;
  const double found_mean = evidence[best] / std::max(1, cv::countNonZero(found));
  const int mask_area = cv::countNonZero(mask);
  const double mask_mean = mask_area > 0 ? masked_sum(score, mask) / mask_area : -1e9;
  if (found_mean < mask_mean + o.margin) return cv::Mat();
  // Pieces of the propagated mask that touch the found piece belong to it.
  const cv::Mat grown = dilated(found, 2);
  cv::Mat pieces;
  const int m = cv::connectedComponents(mask, pieces, 8, CV_32S);
  std::vector<uchar> touches(m, 0);
  for (int y = 0; y < pieces.rows; ++y) {
    const int* l = pieces.ptr<int>(y);
    const uchar* g = grown.ptr<uchar>(y);
    for (int x = 0; x < pieces.cols; ++x)
      if (l[x] > 0 && g[x]) touches[l[x]] = 1;
  }
  for (int y = 0; y < pieces.rows; ++y) {
    const int* l = pieces.ptr<int>(y);
    uchar* f = found.ptr<uchar>(y);
    for (int x = 0; x < pieces.cols; ++x)
      if (l[x] > 0 && touches[l[x]]) f[x] = 255;
  }
  return found;
}

cv::Mat emerged_parts(const cv::Mat& image, const cv::Mat& pull, const cv::Mat& mask,
                      const ColourModels& key, double reference_area,
                      const RedetectOptions& redetect, const EmergedOptions& o,
                      const cv::Rect& region) {
  CV_Assert(image.type() == CV_8UC3 && pull.type() == CV_32FC2 && mask.type() == CV_8UC1);
  CV_Assert(image.size() == pull.size() && image.size() == mask.size());
  cv::Mat out = cv::Mat::zeros(image.size(), CV_8UC1);
  if (key.subject.empty() || key.background.empty() || reference_area < 1) return out;
  const cv::Mat score = subject_evidence(image, pull, mask, key, reference_area, redetect);
  const cv::Mat cut = cut_in_region(image, score, region, redetect.smoothness);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(cut, labels, stats, centroids, 8, CV_32S);
  const int reach = std::max(1, static_cast<int>(std::lround(o.reach * std::sqrt(reference_area))));
  const cv::Mat near_mask = dilated(mask, reach);
  std::vector<double> evidence(n, 0.0);
  std::vector<int> on_mask(n, 0), near(n, 0);
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const float* s = score.ptr<float>(y);
    const uchar* m = mask.ptr<uchar>(y);
    const uchar* g = near_mask.ptr<uchar>(y);
    for (int x = 0; x < labels.cols; ++x) {
      if (l[x] == 0) continue;
      evidence[l[x]] += s[x];
      if (m[x]) ++on_mask[l[x]];
      if (g[x]) ++near[l[x]];
    }
  }
  // The pieces in the order of their labels (the image's raster order): repeatable.
  double room = o.max_area * reference_area - cv::countNonZero(mask);
  for (int i = 1; i < n; ++i) {
    const double area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area < o.min_area * reference_area || on_mask[i] > 0.1 * area || near[i] == 0) continue;
    if (evidence[i] < o.min_evidence * area || area > room) continue;
    out.setTo(255, labels == i);
    room -= area;
  }
  return out;
}

bool LossTracker::update(double area) {
  const double largest =
      recent_.empty() ? area : *std::max_element(recent_.begin(), recent_.end());
  if (!lost_ && !recent_.empty() && area < collapse_ * largest) {
    lost_ = true;
    reference_ = largest;
  }
  if (!lost_) {
    recent_.push_back(area);
    if (static_cast<int>(recent_.size()) > window_) recent_.erase(recent_.begin());
  }
  return lost_;
}

void LossTracker::found(double area) {
  lost_ = false;
  recent_.assign(1, area);
}

}  // namespace s3o
