#include "s3o/segmentation/local_classifiers.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace s3o {

namespace {

// Distance of every pixel to the outline of `mask` (between an inside and an outside
// pixel), in pixels.
cv::Mat outline_distance(const cv::Mat& mask) {
  cv::Mat inside, outside;
  cv::distanceTransform(mask, inside, cv::DIST_L2, cv::DIST_MASK_5);
  cv::distanceTransform(~mask, outside, cv::DIST_L2, cv::DIST_MASK_5);
  cv::Mat d(mask.size(), CV_32F);
  for (int y = 0; y < mask.rows; ++y) {
    const float* i = inside.ptr<float>(y);
    const float* o = outside.ptr<float>(y);
    float* out = d.ptr<float>(y);
    for (int x = 0; x < mask.cols; ++x) out[x] = i[x] > 0 ? i[x] - 0.5f : o[x] - 0.5f;
  }
  return d;
}

float sigmoid(double log_odds) {
  const double v = std::max(-30.0, std::min(30.0, log_odds));
  return static_cast<float>(1.0 / (1.0 + std::exp(-v)));
}

// One window's share: sum of weight * P(subject) and of weight over its rectangle.
struct WindowResult {
  cv::Rect rect;
  cv::Mat weighted, weight, colour;  // CV_32F
};

}  // namespace

LocalProbability local_probability(const cv::Mat& previous, const cv::Mat& previous_mask,
                                   const cv::Mat& image, const cv::Mat& warped, const cv::Mat& pull,
                                   const ColourModel& global_foreground,
                                   const ColourModel& global_background,
                                   const LocalClassifierOptions& o, uint64_t seed,
                                   const cv::Mat& reliable) {
  CV_Assert(previous.type() == CV_8UC3 && image.type() == CV_8UC3 && previous.size() == image.size());
  CV_Assert(previous_mask.type() == CV_8UC1 && warped.type() == CV_8UC1 && pull.type() == CV_32FC2);
  const cv::Rect frame(0, 0, image.cols, image.rows);
  const int R = std::max(2, o.radius);
  LocalProbability out;

  // Window centres evenly along every outline of the warped mask (holes included).
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(warped.clone(), contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  const double step = std::max(1.0, o.spacing * R);
  std::vector<cv::Point> centres;
  for (const auto& c : contours) {
    const int n = static_cast<int>(c.size());
    const int count = std::max(1, static_cast<int>(std::lround(n / step)));
    for (int i = 0; i < count; ++i) centres.push_back(c[static_cast<size_t>(i) * n / count]);
  }
  out.windows = static_cast<int>(centres.size());

  const cv::Mat dist_now = outline_distance(warped);
  const cv::Mat dist_before = outline_distance(previous_mask);
  const double sigma_c2 = static_cast<double>(R) * R;  // SnapCut: half the window size
  const double sigma_max = 2.0 * R;                    // SnapCut: the window size
  const double cut = std::min(0.99, o.confidence_cutoff);
  const double a = (sigma_max - o.sigma_min) / ((1 - cut) * (1 - cut));

  std::vector<WindowResult> results(centres.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(centres.size())), [&](const cv::Range& range) {
    for (int k = range.start; k < range.end; ++k) {
      const cv::Point ct = centres[k];
      const cv::Vec2f f = pull.at<cv::Vec2f>(ct);
      const cv::Point cs(static_cast<int>(std::lround(ct.x + f[0])), static_cast<int>(std::lround(ct.y + f[1])));
      const cv::Rect rt = cv::Rect(ct.x - R, ct.y - R, 2 * R, 2 * R) & frame;
      const cv::Rect rs = cv::Rect(cs.x - R, cs.y - R, 2 * R, 2 * R) & frame;
      WindowResult& res = results[k];
      res.rect = rt;
      if (rt.area() == 0) continue;

      // Local colour models, learned on the previous frame where this window came from.
      ColourModel fg = global_foreground, bg = global_background;
      bool local_fg = false;
      if (rs.area() > 0) {
        const cv::Mat img = previous(rs), m = previous_mask(rs);
        const cv::Mat fm = m.clone(), bm = m == 0;
        const int nf = cv::countNonZero(fm), nb = cv::countNonZero(bm);
        if (nf >= o.min_samples) {
          fg = fit_colour_model(colour_samples(img, fm, 2000), o.components, seed + 2 * k);
          local_fg = true;
        }
        if (nb >= o.min_samples)
          bg = fit_colour_model(colour_samples(img, bm, 2000), o.components, seed + 2 * k + 1);
      }
      // Colour confidence: how well these models tell the previous frame's own labels,
      // weighted towards the outline (SnapCut's f_c).
      double fc = 0;
      if (o.mix_shape && rs.area() > 0) {
        double num = 0, den = 0;
        for (int y = rs.y; y < rs.y + rs.height; ++y) {
          const cv::Vec3b* p = previous.ptr<cv::Vec3b>(y);
          const uchar* m = previous_mask.ptr<uchar>(y);
          const float* d = dist_before.ptr<float>(y);
          for (int x = rs.x; x < rs.x + rs.width; ++x) {
            const cv::Vec3f c(p[x][0], p[x][1], p[x][2]);
            const float pc = sigmoid(fg.log_likelihood(c) - bg.log_likelihood(c));
            const double w = std::exp(-d[x] * d[x] / sigma_c2);
            num += std::abs((m[x] ? 1.0 : 0.0) - pc) * w;
            den += w;
          }
        }
        fc = den > 0 ? 1 - num / den : 0;
      }
      const double sigma_s = fc > cut ? o.sigma_min + a * (fc - cut) * (fc - cut) : o.sigma_min;
      const double inv_s2 = 1.0 / (sigma_s * sigma_s);

      res.weighted.create(rt.size(), CV_32F);
      res.weight.create(rt.size(), CV_32F);
      res.colour.create(rt.size(), CV_32F);
      for (int y = 0; y < rt.height; ++y) {
        const cv::Vec3b* p = image.ptr<cv::Vec3b>(rt.y + y) + rt.x;
        const uchar* w = warped.ptr<uchar>(rt.y + y) + rt.x;
        const float* d = dist_now.ptr<float>(rt.y + y) + rt.x;
        const uchar* ok = reliable.empty() ? nullptr : reliable.ptr<uchar>(rt.y + y) + rt.x;
        float* pw = res.weighted.ptr<float>(y);
        float* ww = res.weight.ptr<float>(y);
        float* cw = res.colour.ptr<float>(y);
        for (int x = 0; x < rt.width; ++x) {
          const cv::Vec3f c(p[x][0], p[x][1], p[x][2]);
          double lf = fg.log_likelihood(c);
          if (local_fg && o.anchor > 0) {
            // log((1 - a) p_window + a p_global), kept finite
            const double lg = global_foreground.log_likelihood(c), top = std::max(lf, lg);
            lf = top + std::log((1 - o.anchor) * std::exp(lf - top) + o.anchor * std::exp(lg - top));
          }
          const double lo = std::max(-8.0, std::min(8.0, lf - bg.log_likelihood(c)));
          const float pc = sigmoid(lo);
          const float fs = (!o.mix_shape || (ok && !ok[x])) ? 0.f : static_cast<float>(1 - std::exp(-d[x] * d[x] * inv_s2));
          const float pf = fs * (w[x] ? 1.f : 0.f) + (1 - fs) * pc;
          // Nearer window centres count more (SnapCut's 1 / (|x - c| + eps)).
          const double dx = rt.x + x - ct.x, dy = rt.y + y - ct.y;
          const float weight = static_cast<float>(1.0 / (std::sqrt(dx * dx + dy * dy) + 0.1 * R));
          pw[x] = pf * weight;
          ww[x] = weight;
          cw[x] = static_cast<float>(lo) * weight;
        }
      }
    }
  });

  // Sum the windows in their order, so the result does not depend on the threads.
  cv::Mat num = cv::Mat::zeros(image.size(), CV_32F), den = cv::Mat::zeros(image.size(), CV_32F);
  cv::Mat col = cv::Mat::zeros(image.size(), CV_32F);
  for (const auto& r : results) {
    if (r.weighted.empty()) continue;
    num(r.rect) += r.weighted;
    den(r.rect) += r.weight;
    col(r.rect) += r.colour;
  }
  out.colour = cv::Mat::zeros(image.size(), CV_32F);
  cv::divide(col, den, out.colour);  // 0 where den is 0 (OpenCV's division by zero)
  out.covered = den > 0;
  out.probability.create(image.size(), CV_32F);
  for (int y = 0; y < image.rows; ++y) {
    const float* n = num.ptr<float>(y);
    const float* d = den.ptr<float>(y);
    const uchar* w = warped.ptr<uchar>(y);
    float* p = out.probability.ptr<float>(y);
    for (int x = 0; x < image.cols; ++x) p[x] = d[x] > 0 ? n[x] / d[x] : (w[x] ? 1.f : 0.f);
  }
  return out;
}

}  // namespace s3o
