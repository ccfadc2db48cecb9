#include "s3o/segmentation/background_model.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace s3o {

namespace {

// A pixel's noise in units of its spread: twice the median distance (measured on DAVIS
// breakdance: 3 lost the dancer's legs against the crowd, 1.5 took in swaying people).
constexpr float kSpread = 2.f;

// The median flow magnitude (pixels) from `a` to `b`.
double median_motion(const cv::Mat& a, const cv::Mat& b, const FlowOptions& flow) {
  const cv::Mat f = compute_flow(a, b, flow);
  std::vector<float> m;
  m.reserve(f.total() / 4 + 1);
  for (int y = 0; y < f.rows; y += 2) {
    const cv::Vec2f* p = f.ptr<cv::Vec2f>(y);
    for (int x = 0; x < f.cols; x += 2) m.push_back(std::hypot(p[x][0], p[x][1]));
  }
  std::nth_element(m.begin(), m.begin() + m.size() / 2, m.end());
  return m[m.size() / 2];
}

cv::Mat lab(const cv::Mat& bgr) {
  cv::Mat f, out;
  bgr.convertTo(f, CV_32FC3, 1.0 / 255);
  cv::cvtColor(f, out, cv::COLOR_BGR2Lab);
  return out;
}

// Per pixel, the distance between two CIELAB images (CV_32FC3): CV_32F.
cv::Mat lab_distance(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff = a - b, squared, sum;
  cv::multiply(diff, diff, squared);
  cv::transform(squared, sum, cv::Matx13f(1, 1, 1));
  cv::sqrt(sum, sum);
  return sum;
}

}  // namespace

BackgroundModel still_background(const std::vector<cv::Mat>& frames, const FlowOptions& flow,
                                 const BackgroundModelOptions& o, const Progress& progress) {
  const int T = static_cast<int>(frames.size());
  if (T < 3) return {};
  const cv::Size size = frames[0].size();
  for (const auto& f : frames) CV_Assert(f.type() == CV_8UC3 && f.size() == size);
  const int mid = T / 2;
  for (const auto& [a, b] : {std::pair{0, mid}, std::pair{mid, T - 1}, std::pair{0, T - 1}}) {
    progress.check();
    if (median_motion(frames[a], frames[b], flow) > o.still_motion) return {};
  }
  const int n = std::max(3, std::min(T, o.samples));
  std::vector<int> pick(n);
  for (int i = 0; i < n; ++i) pick[i] = static_cast<int>(std::lround(i * (T - 1.0) / (n - 1)));
  BackgroundModel model;
  model.image.create(size, CV_8UC3);
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    std::vector<uchar> v(n);
    for (int y = rows.start; y < rows.end; ++y) {
      uchar* out = model.image.ptr<uchar>(y);
      for (int x = 0; x < size.width * 3; ++x) {
        for (int i = 0; i < n; ++i) v[i] = frames[pick[i]].ptr<uchar>(y)[x];
        std::nth_element(v.begin(), v.begin() + n / 2, v.end());
        out[x] = v[n / 2];
      }
    }
  });
  progress.check();
  std::vector<cv::Mat> distances(n);
  const cv::Mat b = lab(model.image);
  cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) distances[i] = lab_distance(lab(frames[pick[i]]), b);
  });
  model.spread.create(size, CV_32F);
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    std::vector<float> v(n);
    for (int y = rows.start; y < rows.end; ++y) {
      float* out = model.spread.ptr<float>(y);
      for (int x = 0; x < size.width; ++x) {
        for (int i = 0; i < n; ++i) v[i] = distances[i].ptr<float>(y)[x];
        std::nth_element(v.begin(), v.begin() + n / 2, v.end());
        out[x] = v[n / 2];
      }
    }
  });
  progress.check();
  return model;
}

cv::Mat background_log_odds(const cv::Mat& image, const BackgroundModel& background, const cv::Rect& roi) {
  CV_Assert(image.type() == CV_8UC3 && !background.empty() && image.size() == background.image.size());
  CV_Assert((roi & cv::Rect(0, 0, image.cols, image.rows)) == roi);
  const cv::Mat distance = lab_distance(lab(image), lab(background.image));
  std::vector<float> sample;
  sample.reserve(image.total() / 4 + 1);
  for (int y = 0; y < image.rows; y += 2) {
    const float* d = distance.ptr<float>(y);
    for (int x = 0; x < image.cols; x += 2) sample.push_back(d[x]);
  }
  std::nth_element(sample.begin(), sample.begin() + sample.size() / 2, sample.end());
  const float floor = static_cast<float>(std::max(2.0, 2.0 * sample[sample.size() / 2]));
  cv::Mat out(roi.size(), CV_32F);
  for (int y = 0; y < roi.height; ++y) {
    const float* d = distance.ptr<float>(roi.y + y) + roi.x;
    const float* s = background.spread.ptr<float>(roi.y + y) + roi.x;
    float* o = out.ptr<float>(y);
    for (int x = 0; x < roi.width; ++x) {
      const float noise = std::max(floor, kSpread * s[x]);
      o[x] = std::max(-1.f, std::min(4.f, (d[x] - noise) / noise));
    }
  }
  return out;
}

bool sees_subject(const BackgroundModel& background, const cv::Mat& image, const cv::Rect& box,
                  double fraction) {
  if (background.empty() || box.area() == 0) return false;
  const cv::Mat cue = background_log_odds(image, background, box);
  return cv::countNonZero(cue > 0) >= fraction * box.area();
}

}  // namespace s3o
