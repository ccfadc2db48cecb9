#include "s3o/segmentation/background_model.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace s3o {

namespace {

// A pixel's noise in units of its spread: twice the median distance, what measured best on
// DAVIS breakdance (more loses the dancer's dark legs against the crowd, less takes in
// the swaying people).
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

// Per pixel and channel, the median of `images` (one size and type, T of uchar or float
// channels).
template <typename T>
cv::Mat pixel_median(const std::vector<cv::Mat>& images) {
  const int n = static_cast<int>(images.size());
  cv::Mat out(images[0].size(), images[0].type());
  const int width = out.cols * out.channels();
  cv::parallel_for_(cv::Range(0, out.rows), [&](const cv::Range& rows) {
    std::vector<T> v(n);
    for (int y = rows.start; y < rows.end; ++y) {
      T* o = out.ptr<T>(y);
      for (int x = 0; x < width; ++x) {
        for (int i = 0; i < n; ++i) v[i] = images[i].ptr<T>(y)[x];
        std::nth_element(v.begin(), v.begin() + n / 2, v.end());
        o[x] = v[n / 2];
      }
    }
  });
  return out;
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
  std::vector<cv::Mat> picked(n);
  for (int i = 0; i < n; ++i) picked[i] = frames[static_cast<int>(std::lround(i * (T - 1.0) / (n - 1)))];
  BackgroundModel model;
  model.image = pixel_median<uchar>(picked);
  model.lab = lab(model.image);
  progress.check();
  std::vector<cv::Mat> distances(n);
  cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) distances[i] = lab_distance(lab(picked[i]), model.lab);
  });
  model.spread = pixel_median<float>(distances);
  progress.check();
  return model;
}

cv::Mat background_log_odds(const cv::Mat& image, const BackgroundModel& background, const cv::Rect& roi) {
  CV_Assert(image.type() == CV_8UC3 && !background.empty() && image.size() == background.image.size());
  CV_Assert((roi & cv::Rect(0, 0, image.cols, image.rows)) == roi);
  const cv::Mat distance = lab_distance(lab(image), background.lab);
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
