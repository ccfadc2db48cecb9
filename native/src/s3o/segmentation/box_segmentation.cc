#include "s3o/segmentation/box_segmentation.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "s3o/segmentation/colour_model.h"
#include "s3o/segmentation/graph_cut.h"
#include "s3o/footage/mask_ops.h"
#include "s3o/segmentation/motion_cue.h"

namespace s3o {

namespace {

// Colour samples per model: enough for the Gaussians, few enough to be quick.
constexpr int kSamples = 4000;
// Colour log-odds beyond this say nothing more.
constexpr double kColourLimit = 30;
// Between the k-means seeds of restarts, clear of the offsets one run adds to its seed.
constexpr uint64_t kRestartStride = 7919;

cv::Mat region(cv::Size size, const cv::Rect& r) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  m(r).setTo(255);
  return m;
}

// Ranks of `values` in [0, 1] (1 = the largest), added into `score` times `weight`.
void add_ranks(std::vector<std::pair<float, int>>& values, float weight, std::vector<float>* score) {
  std::stable_sort(values.begin(), values.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  const float n = static_cast<float>(std::max<size_t>(1, values.size() - 1));
  for (size_t j = 0; j < values.size(); ++j)
    (*score)[values[j].second] += weight * static_cast<float>(j) / n;
}

cv::Mat finish(cv::Mat mask, const cv::Mat& strokes) {
  const double area = std::max(1, cv::countNonZero(mask));
  keep_pieces(mask, cv::Mat(), 0, 0.01 * area);
  apply_strokes(mask, strokes);
  return mask;
}

// The colour log-odds against a background that also knows what lies beside the box at
// the same height: a band of rows outside the box often holds the very background (trees
// on a horizon, a wall) that reaches into the box behind the subject, and a model of the
// whole frame gives it too few Gaussians to tell it from the subject's dark parts. The
// background's likelihood is the even mixture of the whole frame's and the band's.
cv::Mat banded_log_odds(const cv::Mat& image, const cv::Rect& roi, const cv::Rect& box,
                        const cv::Mat& mask, const ColourModel& fg, const ColourModel& bg,
                        int bands, int components, uint64_t seed) {
  cv::Mat lo(roi.size(), CV_32F);
  cv::Mat outside = mask == 0;
  outside(box).setTo(0);
  const double h = static_cast<double>(box.height) / bands;
  const double log_half = std::log(0.5);
  for (int b = 0; b < bands; ++b) {
    const int y0 = box.y + static_cast<int>(std::lround(b * h));
    const int y1 = box.y + static_cast<int>(std::lround((b + 1) * h));
    // Samples from the band and half a band either side, beside the box.
    const int s0 = std::max(0, static_cast<int>(y0 - 0.5 * h));
    const int s1 = std::min(image.rows, static_cast<int>(std::ceil(y1 + 0.5 * h)));
    cv::Mat band_region = cv::Mat::zeros(image.size(), CV_8UC1);
    outside.rowRange(s0, s1).copyTo(band_region.rowRange(s0, s1));
    const ColourModel near = fit_colour_model(colour_samples(image, band_region, kSamples / 2),
                                              components, seed + 31 * static_cast<uint64_t>(b));
    // Rows of the roi this band stands for: the roi above the box takes the first band,
    // below it the last.
    const int r0 = b == 0 ? roi.y : y0;
    const int r1 = b == bands - 1 ? roi.y + roi.height : y1;
    for (int y = std::max(r0, roi.y); y < std::min(r1, roi.y + roi.height); ++y) {
      const cv::Vec3b* p = image.ptr<cv::Vec3b>(y);
      float* l = lo.ptr<float>(y - roi.y);
      for (int x = roi.x; x < roi.x + roi.width; ++x) {
        const cv::Vec3f c(p[x][0], p[x][1], p[x][2]);
        const double a = log_half + bg.log_likelihood(c);
        double back = a;
        if (!near.empty()) {
          const double n = log_half + near.log_likelihood(c);
          back = std::max(a, n) + std::log1p(std::exp(-std::abs(a - n)));
        }
        const double v = fg.log_likelihood(c) - back;
        l[x - roi.x] = static_cast<float>(std::max(-kColourLimit, std::min(kColourLimit, v)));
      }
    }
  }
  return lo;
}

// The background that matters is the near one: the box grown by half its size.
cv::Rect near_box(cv::Size size, const cv::Rect& box) {
  const int gx = box.width / 2 + 8, gy = box.height / 2 + 8;
  return cv::Rect(box.x - gx, box.y - gy, box.width + 2 * gx, box.height + 2 * gy) &
         cv::Rect(0, 0, size.width, size.height);
}

// Motion against the background, in units of the background's own residual: the flow to
// the neighbour frame, the background's homography fitted around the box. Returns the
// cue (empty when off, without a neighbour, or when the homography cannot be fitted) and
// sets `residual` to the raw residual (pixels) the cue was scaled from.
cv::Mat motion_cue(const std::vector<cv::Mat>& frames, int frame, const cv::Rect& box,
                   const BoxSegmentationOptions& o, const Progress& progress, cv::Mat* residual) {
  const cv::Mat& image = frames[frame];
  const int T = static_cast<int>(frames.size());
  *residual = cv::Mat();
  if (o.motion_weight <= 0 || T < 2) return cv::Mat();
  const cv::Rect roi = near_box(image.size(), box);
  cv::Mat near_outside = region(image.size(), roi);
  near_outside(box).setTo(0);
  const cv::Mat pull = compute_flow(image, frames[frame + 1 < T ? frame + 1 : frame - 1], o.flow);
  progress.check();
  *residual = background_motion_residual(pull, near_outside);
  if (residual->empty()) return cv::Mat();
  std::vector<float> r;
  for (int y = roi.y; y < roi.y + roi.height; y += 2)
    for (int x = roi.x; x < roi.x + roi.width; x += 2)
      if (near_outside.at<uchar>(y, x)) r.push_back(residual->at<float>(y, x));
  double noise = 1;
  if (!r.empty()) {
    std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
    noise = std::max(1.0, 2.0 * r[r.size() / 2]);
  }
  // One-sided: moving against the background says subject (up to +4); moving with it
  // says background only weakly (down to -2), since a subject may stand still.
  cv::Mat motion = (*residual - noise) * (1.0 / noise);
  cv::max(motion, -2.0, motion);
  cv::min(motion, 4.0, motion);
  return motion;
}

cv::Mat segment_grabcut(const cv::Mat& image, const cv::Rect& box, const cv::Mat& strokes,
                        const BoxSegmentationOptions& o, const Progress& progress) {
  cv::Mat gc(image.size(), CV_8UC1, cv::Scalar(cv::GC_BGD));
  gc(box).setTo(cv::GC_PR_FGD);
  if (!strokes.empty()) {
    gc.setTo(cv::GC_FGD, strokes == kCutSubject);
    gc.setTo(cv::GC_BGD, strokes == kCutBackground);
  }
  cv::Mat bgd, fgd;
  // GrabCut's k-means draws from OpenCV's thread-local generator: seed it. One iteration
  // per call (the later ones continue from the models learned) so cancel is checked often.
  cv::theRNG() = cv::RNG(o.seed);
  for (int i = 0; i < o.iterations; ++i) {
    progress.check();
    cv::grabCut(image, gc, cv::Rect(), bgd, fgd, 1, i == 0 ? cv::GC_INIT_WITH_MASK : cv::GC_EVAL);
  }
  return finish((gc & 1) * 255, strokes);
}

cv::Mat segment_iterated(const std::vector<cv::Mat>& frames, int frame, const cv::Rect& box,
                         const cv::Mat& strokes, const BoxSegmentationOptions& o,
                         const Progress& progress, const BackgroundModel& background) {
  const cv::Mat& image = frames[frame];
  const cv::Rect roi = near_box(image.size(), box);
  cv::Mat near_outside = region(image.size(), roi);
  near_outside(box).setTo(0);

  cv::Mat fixed(image.size(), CV_8UC1, cv::Scalar(kCutBackground));
  fixed(box).setTo(kCutFree);
  if (!strokes.empty()) {
    fixed.setTo(kCutSubject, strokes == kCutSubject);
    fixed.setTo(kCutBackground, strokes == kCutBackground);
  }

  cv::Mat residual;
  const cv::Mat motion = motion_cue(frames, frame, box, o, progress, &residual);
  const cv::Mat still = background.empty() || o.background_weight <= 0
                            ? cv::Mat()
                            : o.background_weight * background_log_odds(image, background, roi);

  // The first subject model: the part of the box least like the background around it.
  auto seed_mask = [&](uint64_t seed) {
    cv::Mat mask = region(image.size(), box);
    if (o.seed_fraction > 0) {
      const ColourModel near_bg = fit_colour_model(colour_samples(image, near_outside, 2 * kSamples),
                                                   o.background_components, seed + 5);
      std::vector<std::pair<float, int>> colour, moving;
      for (int y = box.y; y < box.y + box.height; ++y) {
        const cv::Vec3b* p = image.ptr<cv::Vec3b>(y);
        for (int x = box.x; x < box.x + box.width; ++x) {
          const int i = (y - box.y) * box.width + (x - box.x);
          colour.emplace_back(-static_cast<float>(near_bg.log_likelihood(cv::Vec3f(p[x][0], p[x][1], p[x][2]))), i);
          if (!residual.empty()) moving.emplace_back(residual.at<float>(y, x), i);
        }
      }
      std::vector<float> score(box.area(), 0.f);
      add_ranks(colour, 1.f, &score);
      if (!moving.empty()) add_ranks(moving, static_cast<float>(o.motion_weight), &score);
      std::vector<float> sorted = score;
      const size_t m = static_cast<size_t>(std::lround((1 - std::min(1.0, o.seed_fraction)) * (sorted.size() - 1)));
      std::nth_element(sorted.begin(), sorted.begin() + m, sorted.end());
      const float threshold = sorted[m];
      for (int y = box.y; y < box.y + box.height; ++y) {
        uchar* mm = mask.ptr<uchar>(y);
        for (int x = box.x; x < box.x + box.width; ++x)
          mm[x] = score[(y - box.y) * box.width + (x - box.x)] >= threshold ? 255 : 0;
      }
    }
    apply_strokes(mask, strokes);
    return mask;
  };

  // The GrabCut alternation from the seed mask `from` (of the k-means seed `start`), with
  // the whole frame's background model (bands = 0) or with the banded one.
  auto iterate = [&](const cv::Mat& from, uint64_t start, int bands) {
    cv::Mat m = from.clone();
    for (int it = 0; it < o.iterations; ++it) {
      progress.check();
      const uint64_t seed = start + 17 * static_cast<uint64_t>(it);
      const ColourModel fg = fit_colour_model(colour_samples(image, m, kSamples),
                                              o.subject_components, seed);
      const ColourModel bg = fit_colour_model(colour_samples(image, m == 0, 2 * kSamples),
                                              o.background_components, seed + 1);
      if (fg.empty() || bg.empty()) break;
      cv::Mat lo = bands > 1 ? banded_log_odds(image, roi, box, m, fg, bg, bands,
                                               o.background_components, seed + 2)
                             : colour_log_odds(image, roi, fg, bg, kColourLimit);
      if (!motion.empty()) lo += o.motion_weight * motion(roi);
      if (!still.empty()) lo += still;
      const cv::Mat cut = graph_cut(image(roi), lo, fixed(roi), o.smoothness);
      cv::Mat next = cv::Mat::zeros(image.size(), CV_8UC1);
      cut.copyTo(next(roi));
      if (cv::countNonZero(next) == 0) break;  // keep the last non-empty labelling
      m = next;
    }
    return m;
  };
  // One run from the k-means seed `start`: the plain alternation, then the banded one kept
  // when it takes out a real part of the plain result (background_drop_min) but not so
  // much that it must be the subject itself, whose colours the crowd or wall beside it
  // share (background_drop_max).
  auto run = [&](uint64_t start) {
    const cv::Mat from = seed_mask(start);  // shared by the plain and the banded run
    cv::Mat mask = finish(iterate(from, start, 0), strokes);
    if (o.background_bands > 1) {
      const cv::Mat banded = finish(iterate(from, start, o.background_bands), strokes);
      const double ratio = cv::countNonZero(banded) / std::max(1.0, static_cast<double>(cv::countNonZero(mask)));
      if (ratio <= 1 - o.background_drop_min && ratio >= 1 - o.background_drop_max) mask = banded;
    }
    return mask;
  };
  // k-means from another seed can settle the alternation in another local minimum (on
  // DAVIS breakdance the dancer whole or without his legs, on horsejump-high the horse
  // with or without the hedge behind it), and the wrong one may be the commoner, so a
  // vote would not do. The motion cue tells them apart: of `restarts` runs keep the one
  // whose subject stands out most from the rest of the box in motion against the
  // background. Without the cue there is nothing to choose by, and one run is made.
  const int restarts = motion.empty() ? 1 : o.restarts;
  std::vector<cv::Mat> runs;
  for (int r = 0; r < restarts; ++r)
    runs.push_back(run(o.seed + kRestartStride * static_cast<uint64_t>(r)));
  return runs[most_moving(runs, motion, box)];
}

}  // namespace

double motion_contrast(const cv::Mat& motion, const cv::Mat& mask, const cv::Rect& box) {
  CV_Assert(motion.type() == CV_32F && mask.type() == CV_8UC1 && motion.size() == mask.size());
  double in = 0, out = 0;
  int n_in = 0, n_out = 0;
  for (int y = box.y; y < box.y + box.height; ++y) {
    const float* m = motion.ptr<float>(y);
    const uchar* l = mask.ptr<uchar>(y);
    for (int x = box.x; x < box.x + box.width; ++x) {
      if (l[x]) in += m[x], ++n_in;
      else out += m[x], ++n_out;
    }
  }
  return (n_in ? in / n_in : 0) - (n_out ? out / n_out : 0);
}

size_t most_moving(const std::vector<cv::Mat>& masks, const cv::Mat& motion, const cv::Rect& box) {
  CV_Assert(!masks.empty());
  if (motion.empty()) return 0;
  size_t best = 0;
  double best_contrast = 0;
  for (size_t i = 0; i < masks.size(); ++i) {
    const double c = motion_contrast(motion, masks[i], box);
    if (i == 0 || c > best_contrast) best_contrast = c, best = i;
  }
  return best;
}

cv::Mat box_motion(const std::vector<cv::Mat>& frames, int frame, const cv::Rect& box,
                   const BoxSegmentationOptions& options, const Progress& progress) {
  CV_Assert(frame >= 0 && frame < static_cast<int>(frames.size()));
  cv::Mat residual;
  return motion_cue(frames, frame, box, options, progress, &residual);
}

cv::Mat segment_box(const std::vector<cv::Mat>& frames, int frame, const cv::Rect& box,
                    const cv::Mat& strokes, const BoxSegmentationOptions& options,
                    const Progress& progress, const BackgroundModel& background) {
  CV_Assert(frame >= 0 && frame < static_cast<int>(frames.size()));
  const cv::Mat& image = frames[frame];
  CV_Assert(image.type() == CV_8UC3 && box.area() > 0 &&
            (box & cv::Rect(0, 0, image.cols, image.rows)) == box);
  if (options.method == "grabcut") return segment_grabcut(image, box, strokes, options, progress);
  return segment_iterated(frames, frame, box, strokes, options, progress, background);
}

}  // namespace s3o
