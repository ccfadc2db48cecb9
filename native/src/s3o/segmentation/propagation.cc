#include "s3o/segmentation/propagation.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "s3o/flow/flow.h"
#include "s3o/segmentation/background_model.h"
#include "s3o/segmentation/graph_cut.h"
#include "s3o/segmentation/local_classifiers.h"
#include "s3o/footage/mask_ops.h"
#include "s3o/segmentation/motion_cue.h"

namespace s3o {

namespace {

// Colour log-odds beyond this say nothing more (one odd colour cannot outvote the rest).
constexpr double kColourLimit = 8.0;

// The shape prior's log-odds that a pixel at signed distance `d` (working pixels at a long
// side of 480; > 0 inside) from the warped outline is subject. Fitted by logistic
// regression, beside the local colour, global colour and motion cues, to one-step DIS
// warps of the DAVIS masks (dog, goat, libby, breakdance, horsejump-high, every other
// frame). It saturates: a pixel far outside the warped mask is unlikely subject, but
// strong colour evidence still wins it back.
double shape_log_odds(double d) {
  static const double knots[] = {-30, -20, -14, -10, -7, -5, -3, -2, -1, 0,
                                 1,   2,   3,   5,   7,  10, 14, 20, 30};
  static const double values[] = {-2.55, -2.68, -1.82, -1.59, -1.36, -1.26, -1.11,
                                  -0.85, -0.82, -0.09, 0.65,  0.79,  1.05,  1.19,
                                  1.29,  1.42,  1.43,  1.58,  1.58};
  constexpr int n = sizeof(knots) / sizeof(knots[0]);
  if (d <= knots[0]) return values[0];
  if (d >= knots[n - 1]) return values[n - 1];
  int i = 0;
  while (i + 2 < n && d > knots[i + 1]) ++i;
  const double t = (d - knots[i]) / (knots[i + 1] - knots[i]);
  return values[i] + t * (values[i + 1] - values[i]);
}

cv::Mat whole(const cv::Mat& part, const cv::Rect& r, cv::Size size) {
  cv::Mat out = cv::Mat::zeros(size, CV_8UC1);
  part.copyTo(out(r));
  return out;
}

bool area_ok(const cv::Mat& result, int warped_area, double cap) {
  if (cap <= 0) return true;
  const double ratio = cv::countNonZero(result) / static_cast<double>(std::max(1, warped_area));
  return ratio <= 1 + cap && ratio >= 1 / (1 + cap);
}

cv::Mat step_grabcut(const PropagationInput& in, const cv::Mat& warped, const cv::Mat& distance,
                     double band, uint64_t seed) {
  const cv::Mat& image = in.image;
  cv::Rect roi = cv::boundingRect(distance > -band - 1);
  if (!in.strokes.empty()) roi |= cv::boundingRect(in.strokes == kCutSubject);
  roi &= cv::Rect(0, 0, image.cols, image.rows);
  cv::Mat gc(roi.size(), CV_8UC1);
  for (int y = 0; y < roi.height; ++y) {
    const float* d = distance.ptr<float>(roi.y + y) + roi.x;
    const uchar* s = in.strokes.empty() ? nullptr : in.strokes.ptr<uchar>(roi.y + y) + roi.x;
    uchar* g = gc.ptr<uchar>(y);
    for (int x = 0; x < roi.width; ++x) {
      if (s && s[x] == kCutSubject) g[x] = cv::GC_FGD;
      else if (s && s[x] == kCutBackground) g[x] = cv::GC_BGD;
      else if (d[x] > band) g[x] = cv::GC_FGD;
      else if (d[x] < -band) g[x] = cv::GC_BGD;
      else g[x] = d[x] > 0 ? cv::GC_PR_FGD : cv::GC_PR_BGD;
    }
  }
  cv::Mat bgd, fgd;
  // GrabCut's k-means draws from OpenCV's thread-local generator: seed it.
  cv::theRNG() = cv::RNG(seed);
  cv::grabCut(image(roi), gc, cv::Rect(), bgd, fgd, 2, cv::GC_INIT_WITH_MASK);
  return whole((gc & 1) * 255, roi, image.size());
}

cv::Mat step_local(const PropagationInput& in, const cv::Mat& warped, const cv::Mat& distance,
                   int warped_area, const SegmentationOptions& o, uint64_t seed, bool* kept_warped) {
  const cv::Mat& image = in.image;
  const double size = std::sqrt(static_cast<double>(warped_area));
  LocalClassifierOptions lo;
  lo.radius = std::max(4, static_cast<int>(std::lround(o.window * size)));
  lo.sigma_min = o.sigma_min;
  lo.confidence_cutoff = o.confidence_cutoff;
  lo.mix_shape = o.method == "snapcut";
  lo.anchor = o.window_anchor;
  const LocalProbability lp =
      local_probability(in.previous_image, in.previous_mask, image, warped, in.pull,
                        in.running.subject, in.running.background, lo, seed, in.valid);

  // Windows cover what may change; every other pixel keeps its warped label.
  cv::Rect r = cv::boundingRect(lp.covered | warped);
  if (!in.strokes.empty()) r |= cv::boundingRect(in.strokes == kCutSubject);
  r &= cv::Rect(0, 0, image.cols, image.rows);
  cv::Mat fixed(r.size(), CV_8UC1, cv::Scalar(kCutFree));
  fixed.setTo(kCutSubject, (lp.covered(r) == 0) & (warped(r) > 0));
  fixed.setTo(kCutBackground, (lp.covered(r) == 0) & (warped(r) == 0));
  if (!in.strokes.empty()) {
    fixed.setTo(kCutSubject, in.strokes(r) == kCutSubject);
    fixed.setTo(kCutBackground, in.strokes(r) == kCutBackground);
  }

  // Evidence that does not depend on the shape.
  cv::Mat extra = cv::Mat::zeros(r.size(), CV_32F);
  if (o.motion_weight > 0) {
    MotionCueOptions mo;
    mo.outlier = o.motion_outlier;
    mo.stray_fraction = o.motion_stray;
    extra += o.motion_weight * motion_log_odds(in.pull, warped, mo)(r);
  }
  if (o.global_weight > 0)
    extra += o.global_weight * colour_log_odds(image, r, in.key.subject, in.key.background, kColourLimit);
  if (o.background_weight > 0 && !in.background.empty())
    extra += o.background_weight * background_log_odds(image, in.background, r);

  const bool fusion = o.method == "fusion";
  const double knot_scale = std::max(image.cols, image.rows) / 480.0;
  cv::Mat probability = lp.probability(r).clone();
  double gain = o.shape_gain;
  cv::Mat result;
  for (int attempt = 0; attempt < 2; ++attempt) {
    cv::Mat log_odds(r.size(), CV_32F);
    for (int y = 0; y < r.height; ++y) {
      const float* d = distance.ptr<float>(r.y + y) + r.x;
      const float* c = lp.colour.ptr<float>(r.y + y) + r.x;
      const float* p = probability.ptr<float>(y);
      const float* e = extra.ptr<float>(y);
      float* l = log_odds.ptr<float>(y);
      for (int x = 0; x < r.width; ++x) {
        double v;
        if (fusion) {
          v = gain * shape_log_odds(d[x] / knot_scale) + o.colour_weight * c[x];
        } else {
          const double q = std::min(0.999, std::max(0.001, static_cast<double>(p[x])));
          v = o.colour_weight * std::log(q / (1 - q));
        }
        l[x] = static_cast<float>(v + e[x]);
      }
    }
    result = whole(graph_cut(image(r), log_odds, fixed, o.smoothness), r, image.size());
    if (area_ok(result, warped_area, o.max_area_change)) return result;
    if (attempt == 0) {
      // The area jumped: the colour evidence is fooled; lean on the warped shape.
      gain *= 2;
      cv::Mat w;
      warped(r).convertTo(w, CV_32F, 1.0 / 255);
      probability = 0.5 * (probability + w);
    }
  }
  *kept_warped = true;
  return warped.clone();
}

}  // namespace

cv::Mat propagate_step(const PropagationInput& in, const SegmentationOptions& o, uint64_t seed,
                       bool* kept_warped) {
  bool kept = false;
  if (kept_warped) *kept_warped = false;
  const cv::Mat& image = in.image;
  CV_Assert(image.type() == CV_8UC3 && in.previous_image.type() == CV_8UC3);
  CV_Assert(in.previous_mask.type() == CV_8UC1 && in.pull.type() == CV_32FC2);
  cv::Mat soft;
  in.previous_mask.convertTo(soft, CV_32F, 1.0 / 255);
  cv::Mat warped = warp_backward(soft, in.pull) >= 0.5f;
  if (!in.strokes.empty()) {
    warped.setTo(255, in.strokes == kCutSubject);
    warped.setTo(0, in.strokes == kCutBackground);
  }
  if (o.reach > 0)
    keep_near_largest(warped, o.reach * std::sqrt(std::max(1, cv::countNonZero(in.previous_mask))));
  const int warped_area = cv::countNonZero(warped);
  if (warped_area == 0) return warped;  // the subject left the frame
  const double size = std::sqrt(static_cast<double>(warped_area));
  const cv::Mat distance = signed_distance(warped);

  cv::Mat result = o.method == "grabcut"
                       ? step_grabcut(in, warped, distance, std::max(3.0, o.band * size), seed)
                       : step_local(in, warped, distance, warped_area, o, seed, &kept);
  if (kept_warped) *kept_warped = kept;
  keep_pieces(result, warped, o.min_piece * warped_area, 0.01 * warped_area);
  if (o.reach > 0) keep_near_largest(result, o.reach * size);
  apply_strokes(result, in.strokes);
  return result;
}

}  // namespace s3o
