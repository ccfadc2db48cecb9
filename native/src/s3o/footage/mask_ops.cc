#include "s3o/footage/mask_ops.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace s3o {

namespace {

cv::Mat disc(int r) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
}

int largest_label(const cv::Mat& stats, int n) {
  int largest = 1;
  for (int i = 2; i < n; ++i)
    if (stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(largest, cv::CC_STAT_AREA)) largest = i;
  return largest;
}

// mask(p) = keep[labels(p)].
void relabel(cv::Mat& mask, const cv::Mat& labels, const std::vector<uchar>& keep) {
  for (int y = 0; y < mask.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uchar* m = mask.ptr<uchar>(y);
    for (int x = 0; x < mask.cols; ++x) m[x] = keep[l[x]];
  }
}

}  // namespace

cv::Mat signed_distance(const cv::Mat& mask) {
  CV_Assert(mask.type() == CV_8UC1);
  cv::Mat inside, outside;
  const cv::Mat binary = mask > 0;
  cv::distanceTransform(binary, inside, cv::DIST_L2, cv::DIST_MASK_5);
  cv::distanceTransform(~binary, outside, cv::DIST_L2, cv::DIST_MASK_5);
  cv::Mat d(mask.size(), CV_32F);
  for (int y = 0; y < mask.rows; ++y) {
    const float* i = inside.ptr<float>(y);
    const float* o = outside.ptr<float>(y);
    float* out = d.ptr<float>(y);
    for (int x = 0; x < mask.cols; ++x) out[x] = i[x] > 0 ? i[x] - 0.5f : 0.5f - o[x];
  }
  return d;
}

void keep_near_largest(cv::Mat& mask, double reach) {
  CV_Assert(mask.type() == CV_8UC1);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  if (n <= 2) {
    mask = mask > 0;
    return;
  }
  const int largest = largest_label(stats, n);
  cv::Mat near;
  cv::dilate(labels == largest, near, disc(std::max(1, static_cast<int>(std::lround(reach)))));
  std::vector<uchar> keep(n, 0);
  for (int y = 0; y < mask.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const uchar* d = near.ptr<uchar>(y);
    for (int x = 0; x < mask.cols; ++x)
      if (l[x] > 0 && d[x]) keep[l[x]] = 255;
  }
  relabel(mask, labels, keep);
}

void keep_pieces(cv::Mat& mask, const cv::Mat& prior, double min_piece, double max_hole) {
  CV_Assert(mask.type() == CV_8UC1);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  cv::Mat keep = cv::Mat::zeros(mask.size(), CV_8UC1);
  if (n > 1) {
    std::vector<int> support(n, 0);
    if (!prior.empty()) {
      for (int y = 0; y < mask.rows; ++y) {
        const int* l = labels.ptr<int>(y);
        const uchar* p = prior.ptr<uchar>(y);
        for (int x = 0; x < mask.cols; ++x)
          if (l[x] > 0 && p[x]) ++support[l[x]];
      }
    }
    const int largest = largest_label(stats, n);
    std::vector<uchar> lut(n, 0);
    for (int i = 1; i < n; ++i) {
      const int area = stats.at<int>(i, cv::CC_STAT_AREA);
      const bool supported = !prior.empty() && support[i] * 10 >= area;
      lut[i] = (i == largest || supported || (min_piece > 0 && area >= min_piece)) ? 255 : 0;
    }
    relabel(keep, labels, lut);
  }
  if (max_hole > 0) {
    // Holes: background pieces (4-connected, the dual of 8-connected subject) that do not
    // touch the border.
    cv::Mat background = keep == 0;
    const int m = cv::connectedComponentsWithStats(background, labels, stats, centroids, 4, CV_32S);
    std::vector<uchar> fill(m, 0);
    bool any = false;
    for (int i = 1; i < m; ++i) {
      const int x = stats.at<int>(i, cv::CC_STAT_LEFT), y = stats.at<int>(i, cv::CC_STAT_TOP);
      const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
      const bool border = x == 0 || y == 0 || x + w == mask.cols || y + h == mask.rows;
      if (!border && stats.at<int>(i, cv::CC_STAT_AREA) <= max_hole) fill[i] = 255, any = true;
    }
    if (any) {
      cv::Mat holes(mask.size(), CV_8UC1);
      relabel(holes, labels, fill);
      keep |= holes;
    }
  }
  mask = keep;
}

cv::Mat eroded(const cv::Mat& mask, int r) {
  if (r <= 0) return mask.clone();
  cv::Mat out;
  cv::erode(mask, out, disc(r));
  return cv::countNonZero(out) * 4 >= cv::countNonZero(mask) ? out : mask.clone();
}

cv::Mat dilated(const cv::Mat& mask, int r) {
  if (r <= 0) return mask.clone();
  cv::Mat out;
  cv::dilate(mask, out, disc(r));
  return out;
}

}  // namespace s3o
