#include "s3o/segmentation/segmentation.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <mutex>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/imgproc/detail/gcgraph.hpp>

#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/segmentation/colour_model.h"
#include "s3o/segmentation/frames.h"
#include "s3o/segmentation/local_classifiers.h"
#include "s3o/segmentation/motion_cue.h"

namespace s3o {

namespace {

constexpr const char* kPhase = "masks";
// Labels of the constraint maps: free, or fixed by the user (strokes) or by the trimap.
constexpr uchar kFree = 0, kForeground = 1, kBackground = 2;
// Colour log-odds beyond this say nothing more (one odd colour cannot outvote the prior).
constexpr double kColourLimit = 8.0;
// Colour samples per model and frame: enough for five Gaussians, few enough to be quick.
constexpr int kColourSamples = 4000;
// Frames whose flow is computed together (in parallel) before they are segmented in turn.
constexpr int kFlowChunk = 8;

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string box_text(const SegmentationOptions& o) {
  return number(o.box_x0) + "," + number(o.box_y0) + "," + number(o.box_x1) + "," +
         number(o.box_y1);
}

// The user's strokes of one frame, rasterised at the working resolution: kForeground,
// kBackground or kFree per pixel; later strokes win. Empty when the frame has none.
cv::Mat stroke_map(const std::vector<MaskStroke>& strokes, int frame, cv::Size size, double scale) {
  cv::Mat map;
  for (const auto& s : strokes) {
    if (s.frame != frame) continue;
    if (map.empty()) map = cv::Mat::zeros(size, CV_8UC1);
    const int thickness = std::max(1, static_cast<int>(std::lround(2 * s.radius * scale)));
    const uchar label = s.foreground ? kForeground : kBackground;
    // Continuous pixel coordinates: the pixel holding point (x, y) is (floor x, floor y).
    auto at = [scale](const cv::Point2d& p) {
      return cv::Point(static_cast<int>(std::floor(p.x * scale)), static_cast<int>(std::floor(p.y * scale)));
    };
    if (s.points.size() == 1) {
      cv::circle(map, at(s.points[0]), thickness / 2, label, cv::FILLED);
    } else {
      for (size_t i = 1; i < s.points.size(); ++i)
        cv::line(map, at(s.points[i - 1]), at(s.points[i]), label, thickness);
    }
  }
  return map;
}

// Signed distance to the outline of `mask` (CV_8UC1): positive inside, pixels; the outline
// itself (between an inside and an outside pixel) at 0.
cv::Mat signed_distance(const cv::Mat& mask) {
  cv::Mat inside, outside;
  cv::distanceTransform(mask, inside, cv::DIST_L2, cv::DIST_MASK_5);
  cv::distanceTransform(~mask, outside, cv::DIST_L2, cv::DIST_MASK_5);
  cv::Mat d(mask.size(), CV_32F);
  for (int y = 0; y < mask.rows; ++y) {
    const float* i = inside.ptr<float>(y);
    const float* o = outside.ptr<float>(y);
    float* out = d.ptr<float>(y);
    for (int x = 0; x < mask.cols; ++x) out[x] = i[x] > 0 ? i[x] - 0.5f : 0.5f - o[x];
  }
  return d;
}

// Keeps the components of `mask` the prior supports (at least a tenth of a component's
// pixels in `prior`), or the largest when `prior` is empty; fills holes smaller than
// `max_hole` pixels.
void clean_segment(cv::Mat& mask, const cv::Mat& prior, double max_hole, double min_piece) {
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
    int largest = 1;
    for (int i = 2; i < n; ++i)
      if (stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(largest, cv::CC_STAT_AREA)) largest = i;
    std::vector<uchar> lut(n, 0);
    for (int i = 1; i < n; ++i)
      lut[i] = (i == largest || (!prior.empty() && (support[i] * 10 >= stats.at<int>(i, cv::CC_STAT_AREA) ||
                                                    stats.at<int>(i, cv::CC_STAT_AREA) >= min_piece)))
                   ? 255 : 0;
    for (int y = 0; y < mask.rows; ++y) {
      const int* l = labels.ptr<int>(y);
      uchar* k = keep.ptr<uchar>(y);
      for (int x = 0; x < mask.cols; ++x) k[x] = lut[l[x]];
    }
  }
  if (max_hole > 0) {
    // Holes: background components that do not touch the border (4-connected, the dual of
    // the 8-connected foreground).
    cv::Mat background = ~keep;
    const int m = cv::connectedComponentsWithStats(background, labels, stats, centroids, 4, CV_32S);
    for (int i = 1; i < m; ++i) {
      const int x = stats.at<int>(i, cv::CC_STAT_LEFT), y = stats.at<int>(i, cv::CC_STAT_TOP);
      const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
      const bool border = x == 0 || y == 0 || x + w == mask.cols || y + h == mask.rows;
      if (!border && stats.at<int>(i, cv::CC_STAT_AREA) <= max_hole) keep.setTo(255, labels == i);
    }
  }
  mask = keep;
}

// The shape prior's log-odds that a pixel at signed distance `d` (working pixels at a long
// side of 480; > 0 inside) from the warped outline is subject: fitted by logistic
// regression, beside the local colour and motion cues, to one-step warps of the DAVIS
// masks (dog, goat, libby, breakdance, horsejump-high; DIS flow). It saturates: a pixel
// far outside the warped mask is unlikely subject, but strong colour evidence still wins.
double shape_log_odds(double d) {
  static const double knots[] = {-30, -20, -14, -10, -7, -5, -3, -2, -1, 0, 1, 2, 3, 5, 7, 10, 14, 20, 30};
  static const double values[] = {-2.55, -2.68, -1.82, -1.59, -1.36, -1.26, -1.11, -0.85, -0.82, -0.09,
                                  0.65,  0.79,  1.05,  1.19,  1.29,  1.42,  1.43,  1.58,  1.58};
  constexpr int n = sizeof(knots) / sizeof(knots[0]);
  if (d <= knots[0]) return values[0];
  if (d >= knots[n - 1]) return values[n - 1];
  int i = 0;
  while (i + 2 < n && d > knots[i + 1]) ++i;
  const double t = (d - knots[i]) / (knots[i + 1] - knots[i]);
  return values[i] + t * (values[i + 1] - values[i]);
}

// The one-sided motion cue: log-odds from how far each pixel's flow is from the background's
// homography (fitted outside `mask` grown by `gap`), in units of the background's own
// residual noise: moving against the background says subject (up to +4); moving with it
// says background only weakly (down to -2), since a subject may stand still.
cv::Mat one_sided_motion(const cv::Mat& pull, const cv::Mat& mask, double gap) {
  cv::Mat outside;
  const int g = std::max(1, static_cast<int>(std::lround(gap)));
  cv::dilate(mask, outside, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * g + 1, 2 * g + 1)));
  outside = ~outside;
  const cv::Mat residual = background_motion_residual(pull, outside);
  if (residual.empty()) return cv::Mat();
  std::vector<float> r;
  for (int y = 0; y < residual.rows; y += 3)
    for (int x = 0; x < residual.cols; x += 3)
      if (outside.at<uchar>(y, x)) r.push_back(residual.at<float>(y, x));
  double noise = 1;
  if (!r.empty()) {
    std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
    noise = std::max(1.0, 2.0 * r[r.size() / 2]);
  }
  cv::Mat m = (residual - noise) * (1.0 / noise);
  cv::max(m, -2.0, m);
  cv::min(m, 4.0, m);
  return m;
}

// Keeps the largest component of `mask` and the components within `reach` pixels of it:
// the subject is one body, perhaps cut into nearby pieces by an occluder, so far-away
// pieces are flow outliers or stray matches that would otherwise live on.
void keep_near_largest(cv::Mat& mask, double reach) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  if (n <= 2) return;
  int largest = 1;
  for (int i = 2; i < n; ++i)
    if (stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(largest, cv::CC_STAT_AREA)) largest = i;
  cv::Mat near;
  const int r = std::max(1, static_cast<int>(std::lround(reach)));
  cv::dilate(labels == largest, near, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  std::vector<uchar> keep(n, 0);
  for (int y = 0; y < mask.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const uchar* d = near.ptr<uchar>(y);
    for (int x = 0; x < mask.cols; ++x)
      if (l[x] > 0 && d[x]) keep[l[x]] = 255;
  }
  for (int y = 0; y < mask.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uchar* m = mask.ptr<uchar>(y);
    for (int x = 0; x < mask.cols; ++x) m[x] = keep[l[x]];
  }
}

// Minimum s-t cut of a binary labelling of `image` (CV_8UC3): unary log-odds (> 0 favours
// the subject), `fixed` labels (kForeground, kBackground or kFree per pixel) and
// GrabCut's contrast-sensitive smoothness gamma * exp(-beta |I_p - I_q|^2) / distance on
// the 8-neighbourhood. Returns CV_8UC1 0/255.
cv::Mat graph_cut(const cv::Mat& image, const cv::Mat& log_odds, const cv::Mat& fixed, double gamma) {
  const int W = image.cols, H = image.rows;
  // beta = 1 / (2 <|I_p - I_q|^2>) over the neighbour pairs, as GrabCut.
  double total = 0;
  long pairs = 0;
  auto diff2 = [](const cv::Vec3b& a, const cv::Vec3b& b) {
    const double d0 = a[0] - b[0], d1 = a[1] - b[1], d2 = a[2] - b[2];
    return d0 * d0 + d1 * d1 + d2 * d2;
  };
  for (int y = 0; y < H; ++y) {
    const cv::Vec3b* p = image.ptr<cv::Vec3b>(y);
    const cv::Vec3b* up = y > 0 ? image.ptr<cv::Vec3b>(y - 1) : nullptr;
    for (int x = 0; x < W; ++x) {
      if (x > 0) { total += diff2(p[x], p[x - 1]); ++pairs; }
      if (up) {
        total += diff2(p[x], up[x]); ++pairs;
        if (x > 0) { total += diff2(p[x], up[x - 1]); ++pairs; }
        if (x + 1 < W) { total += diff2(p[x], up[x + 1]); ++pairs; }
      }
    }
  }
  const double beta = total > 0 && pairs > 0 ? 1.0 / (2 * total / pairs) : 0;
  const double diagonal = gamma / std::sqrt(2.0);
  const double hard = 9 * gamma + 10 * kColourLimit + 1e3;

  cv::detail::GCGraph<double> graph(W * H, 2 * 4 * W * H);
  for (int y = 0; y < H; ++y) {
    const cv::Vec3b* p = image.ptr<cv::Vec3b>(y);
    const cv::Vec3b* up = y > 0 ? image.ptr<cv::Vec3b>(y - 1) : nullptr;
    const float* L = log_odds.ptr<float>(y);
    const uchar* f = fixed.ptr<uchar>(y);
    for (int x = 0; x < W; ++x) {
      const int v = graph.addVtx();
      // Source = subject: the source capacity is what labelling the pixel background costs.
      if (f[x] == kForeground) graph.addTermWeights(v, hard, 0);
      else if (f[x] == kBackground) graph.addTermWeights(v, 0, hard);
      else graph.addTermWeights(v, std::max(0.f, L[x]), std::max(0.f, -L[x]));
      if (x > 0) {
        const double w = gamma * std::exp(-beta * diff2(p[x], p[x - 1]));
        graph.addEdges(v, v - 1, w, w);
      }
      if (up) {
        const double w = gamma * std::exp(-beta * diff2(p[x], up[x]));
        graph.addEdges(v, v - W, w, w);
        if (x > 0) {
          const double d = diagonal * std::exp(-beta * diff2(p[x], up[x - 1]));
          graph.addEdges(v, v - W - 1, d, d);
        }
        if (x + 1 < W) {
          const double d = diagonal * std::exp(-beta * diff2(p[x], up[x + 1]));
          graph.addEdges(v, v - W + 1, d, d);
        }
      }
    }
  }
  graph.maxFlow();
  cv::Mat out(H, W, CV_8UC1);
  for (int y = 0; y < H; ++y) {
    uchar* o = out.ptr<uchar>(y);
    for (int x = 0; x < W; ++x) o[x] = graph.inSourceSegment(y * W + x) ? 255 : 0;
  }
  return out;
}

// The background region colour samples come from: a ring around `mask` `ring` pixels wide
// (the whole frame when ring <= 0), minus the mask grown by a little.
cv::Mat background_region(const cv::Mat& mask, double ring, int gap) {
  cv::Mat grown;
  cv::dilate(mask, grown, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * gap + 1, 2 * gap + 1)));
  if (ring <= 0) return ~grown;
  cv::Mat outer;
  const int r = std::max(1, static_cast<int>(std::lround(ring)));
  cv::dilate(mask, outer, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  return outer & ~grown;
}

cv::Mat eroded(const cv::Mat& mask, int r) {
  if (r <= 0) return mask;
  cv::Mat out;
  cv::erode(mask, out, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  // A thin subject would vanish: then take it whole.
  return cv::countNonZero(out) * 4 >= cv::countNonZero(mask) ? out : mask;
}

struct Models {
  ColourModel foreground, background;
};

Models fit_models(const cv::Mat& image, const cv::Mat& mask, const SegmentationOptions& o,
                  uint64_t seed) {
  const double size = std::sqrt(std::max(1, cv::countNonZero(mask)));
  Models m;
  m.foreground = fit_colour_model(colour_samples(image, eroded(mask, 1), kColourSamples),
                                  o.colour_components, seed);
  m.background = fit_colour_model(
      colour_samples(image, background_region(mask, o.background_ring * size, 2), kColourSamples),
      o.colour_components, seed + 1);
  return m;
}

// The options in working pixels.
struct Plan {
  double scale = 1;
  cv::Rect box;                      // working pixels, clipped to the frame
  std::vector<cv::Mat> strokes;      // per frame: stroke_map or empty
};

// Segments the marked frame: GrabCut initialised with the box (and the strokes).
// The marked frame by our own GrabCut-style iteration (colour models refitted to the
// labels, then a graph cut), with the motion cue against the neighbour frame beside colour:
// inside the box, what moves like the background is background.
cv::Mat segment_box_iterated(const std::vector<cv::Mat>& frames, const Plan& plan, int frame,
                             const SegmentationOptions& o, const Progress& progress) {
  const cv::Mat& image = frames[frame];
  const cv::Mat& strokes = plan.strokes[frame];
  const cv::Rect all(0, 0, image.cols, image.rows);
  cv::Mat mask = cv::Mat::zeros(image.size(), CV_8UC1);
  mask(plan.box).setTo(255);
  cv::Mat fixed(image.size(), CV_8UC1, cv::Scalar(kBackground));
  fixed(plan.box).setTo(kFree);
  if (!strokes.empty()) {
    fixed.setTo(kForeground, strokes == kForeground);
    fixed.setTo(kBackground, strokes == kBackground);
    mask.setTo(255, strokes == kForeground);
    mask.setTo(0, strokes == kBackground);
  }
  const int T = static_cast<int>(frames.size());
  cv::Mat pull;
  if (o.box_motion_weight > 0 && T > 1) {
    const int other = frame + 1 < T ? frame + 1 : frame - 1;
    pull = compute_flow(image, frames[other], o.flow);
  }
  // Work on the box grown by half its size: the background that matters is the near one.
  const int gx = plan.box.width / 2 + 8, gy = plan.box.height / 2 + 8;
  const cv::Rect roi = cv::Rect(plan.box.x - gx, plan.box.y - gy, plan.box.width + 2 * gx,
                                plan.box.height + 2 * gy) & all;
  // The first subject model: not the whole box (a loose box holds much background, and
  // GrabCut then keeps it), but the half of the box least like the background outside it
  // in colour and, where the camera or subject moves, in motion.
  if (o.box_seed > 0) {
    cv::Mat outside = ~mask;
    outside &= [&] { cv::Mat r = cv::Mat::zeros(image.size(), CV_8UC1); r(roi).setTo(255); return r; }();
    const ColourModel bg0 = fit_colour_model(colour_samples(image, outside, 2 * kColourSamples),
                                             o.box_background_components, o.seed + 5);
    cv::Mat residual;
    if (!pull.empty()) residual = background_motion_residual(pull, outside);
    std::vector<std::pair<float, int>> colour_rank, motion_rank;
    const cv::Rect b = plan.box;
    for (int y = b.y; y < b.y + b.height; ++y) {
      const cv::Vec3b* p = image.ptr<cv::Vec3b>(y);
      for (int x = b.x; x < b.x + b.width; ++x) {
        const int i = (y - b.y) * b.width + (x - b.x);
        colour_rank.emplace_back(static_cast<float>(bg0.log_likelihood(cv::Vec3f(p[x][0], p[x][1], p[x][2]))), i);
        if (!residual.empty()) motion_rank.emplace_back(-residual.at<float>(y, x), i);
      }
    }
    // Ranks in [0, 1]: 1 = least like the background.
    std::vector<float> score(b.area(), 0.f);
    auto add_ranks = [&score](std::vector<std::pair<float, int>>& v, float weight) {
      std::stable_sort(v.begin(), v.end(), [](const auto& l, const auto& r) { return l.first > r.first; });
      const float n = static_cast<float>(std::max<size_t>(1, v.size() - 1));
      for (size_t j = 0; j < v.size(); ++j) score[v[j].second] += weight * static_cast<float>(j) / n;
    };
    add_ranks(colour_rank, 1.f);
    if (!motion_rank.empty()) add_ranks(motion_rank, static_cast<float>(o.box_motion_weight));
    std::vector<float> sorted = score;
    const size_t m = static_cast<size_t>(std::lround((1 - o.box_seed) * (sorted.size() - 1)));
    std::nth_element(sorted.begin(), sorted.begin() + m, sorted.end());
    const float threshold = sorted[m];
    for (int y = b.y; y < b.y + b.height; ++y) {
      uchar* mm = mask.ptr<uchar>(y);
      for (int x = b.x; x < b.x + b.width; ++x)
        mm[x] = score[(y - b.y) * b.width + (x - b.x)] >= threshold ? 255 : 0;
    }
  }
  cv::Mat box_residual;
  double residual_noise = 1;
  if (!pull.empty()) {
    cv::Mat outside = cv::Mat::zeros(image.size(), CV_8UC1);
    outside(roi).setTo(255);
    outside(plan.box).setTo(0);
    box_residual = background_motion_residual(pull, outside);
    if (!box_residual.empty()) {
      std::vector<float> r;
      for (int y = roi.y; y < roi.y + roi.height; y += 2)
        for (int x = roi.x; x < roi.x + roi.width; x += 2)
          if (outside.at<uchar>(y, x)) r.push_back(box_residual.at<float>(y, x));
      if (!r.empty()) {
        std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
        residual_noise = std::max(1.0, 2.0 * r[r.size() / 2]);
      }
    }
  }
  for (int it = 0; it < o.grabcut_iterations; ++it) {
    progress.check();
    const uint64_t seed = o.seed + 17 * static_cast<uint64_t>(it);
    const ColourModel fg = fit_colour_model(colour_samples(image, mask, kColourSamples),
                                            o.colour_components, seed);
    const cv::Mat outside = o.background_ring > 0 ? background_region(mask, o.background_ring * std::sqrt(std::max(1, cv::countNonZero(mask))), 0) : cv::Mat(~mask);
    const ColourModel bg = fit_colour_model(colour_samples(image, outside, 2 * kColourSamples),
                                            o.box_background_components, seed + 1);
    cv::Mat lo = colour_log_odds(image, roi, fg, bg, o.box_colour_limit);
    if (!pull.empty()) {
      if (o.box_motion_mode == 1) {
        lo += o.box_motion_weight * motion_log_odds(pull, mask, MotionCueOptions())(roi);
      } else if (!box_residual.empty()) {
        // One-sided: moving against the background says subject; moving with it says
        // background only weakly (a subject may stand still).
        cv::Mat m = (box_residual(roi) - residual_noise) * (1.0 / residual_noise);
        cv::max(m, -2.0, m);
        cv::min(m, 4.0, m);
        lo += o.box_motion_weight * m;
      }
    }
    const cv::Mat cut = graph_cut(image(roi), lo, fixed(roi), o.box_smoothness);
    mask = cv::Mat::zeros(image.size(), CV_8UC1);
    cut.copyTo(mask(roi));
    if (cv::countNonZero(mask) == 0) break;
  }
  const double area = std::max(1, cv::countNonZero(mask));
  cv::Mat none;
  clean_segment(mask, none, 0.01 * area, 0);
  if (!strokes.empty()) mask.setTo(255, strokes == kForeground);
  return mask;
}

cv::Mat segment_marked_frame(const cv::Mat& image, const Plan& plan, int frame,
                             const SegmentationOptions& o, const Progress& progress) {
  cv::Mat gc(image.size(), CV_8UC1, cv::Scalar(cv::GC_BGD));
  gc(plan.box).setTo(cv::GC_PR_FGD);
  const cv::Mat& strokes = plan.strokes[frame];
  if (!strokes.empty()) {
    gc.setTo(cv::GC_FGD, strokes == kForeground);
    gc.setTo(cv::GC_BGD, strokes == kBackground);
  }
  cv::Mat bgd, fgd;
  // GrabCut's k-means draws from OpenCV's thread-local generator: seed it. One iteration
  // per call (the later ones continue from the models learned) so cancel is checked often.
  cv::theRNG() = cv::RNG(o.seed);
  for (int i = 0; i < o.grabcut_iterations; ++i) {
    progress.check();
    cv::grabCut(image, gc, cv::Rect(), bgd, fgd, 1, i == 0 ? cv::GC_INIT_WITH_MASK : cv::GC_EVAL);
  }
  cv::Mat mask = (gc & 1) * 255;
  const double area = std::max(1, cv::countNonZero(mask));
  cv::Mat none;
  clean_segment(mask, none, 0.01 * area, 0);
  if (!strokes.empty()) mask.setTo(255, strokes == kForeground);
  return mask;
}

struct StepStats {
  int retries = 0;
  bool fell_back = false;
};

// One propagation step: the mask of `image` (frame t) given the previous frame's mask
// `previous` (frame s), the flow from t to s (`pull`), and its consistency (or empty).
cv::Mat propagate_step(const cv::Mat& previous_image, const cv::Mat& image, const cv::Mat& previous, const cv::Mat& pull,
                  const cv::Mat& valid, const cv::Mat& strokes, const Models& models,
                  const Models& key_models,
                  const SegmentationOptions& o, uint64_t seed, StepStats* stats) {
  cv::Mat soft;
  previous.convertTo(soft, CV_32F, 1.0 / 255);
  const cv::Mat warped_soft = warp_backward(soft, pull);
  cv::Mat warped = warped_soft >= 0.5f;
  if (!strokes.empty()) {
    warped.setTo(255, strokes == kForeground);
    warped.setTo(0, strokes == kBackground);
  }
  if (o.reach > 0) keep_near_largest(warped, o.reach * std::sqrt(std::max(1, cv::countNonZero(previous))));
  const int warped_area = cv::countNonZero(warped);
  if (warped_area == 0) return warped;  // the subject left the frame
  const double size = std::sqrt(static_cast<double>(warped_area));
  const double band = std::max(3.0, o.band * size);
  const cv::Mat distance = signed_distance(warped);

  // The region that may change: the warped mask grown by the band.
  cv::Rect roi = cv::boundingRect(distance > -band - 1);
  if (!strokes.empty()) roi |= cv::boundingRect(strokes == kForeground);
  roi &= cv::Rect(0, 0, image.cols, image.rows);
  const cv::Mat crop = image(roi);
  const cv::Mat d = distance(roi);

  cv::Mat fixed(roi.size(), CV_8UC1, cv::Scalar(kFree));
  fixed.setTo(kForeground, d > band);
  fixed.setTo(kBackground, d < -band);
  if (!strokes.empty()) {
    fixed.setTo(kForeground, strokes(roi) == kForeground);
    fixed.setTo(kBackground, strokes(roi) == kBackground);
  }

  cv::Mat result;
  if (o.method == "snapcut" || o.method == "fusion") {
    const bool fusion = o.method == "fusion";
    LocalClassifierOptions lo;
    lo.radius = std::max(4, static_cast<int>(std::lround(o.window * size)));
    lo.sigma_min = o.sigma_min;
    lo.confidence_cutoff = o.confidence_cutoff;
    cv::Mat sample_ok;
    if (o.trust > 0) {
      // Labels of the previous frame that the marked frame's colour models flatly contradict
      // are likely mistakes carried along: they do not train the local models.
      const cv::Rect all(0, 0, image.cols, image.rows);
      const cv::Mat g = colour_log_odds(previous_image, all, key_models.foreground,
                                        key_models.background, kColourLimit);
      sample_ok = ((previous > 0) & (g > -o.trust)) | ((previous == 0) & (g < o.trust));
    }
    const LocalProbability lp = local_probability(previous_image, previous, image, warped, pull,
                                                  models.foreground, models.background, lo, seed,
                                                  valid, sample_ok);
    cv::Mat motion;
    if (o.motion_weight > 0) {
      if (o.motion_mode == 1) {
        motion = motion_log_odds(pull, warped, MotionCueOptions());
      } else {
        motion = one_sided_motion(pull, warped, o.reach > 0 ? o.reach * size : band);
      }
    }
    double motion_weight = o.motion_weight;
    if (!motion.empty() && o.motion_adaptive) {
      // How far the cue agrees with the warped mask where it speaks, near the outline: a
      // cue that contradicts the shape there (a limb-heavy or a rigidly moving scene) is
      // trusted less.
      double agree = 0, count = 0;
      for (int y = 0; y < motion.rows; y += 2) {
        const float* m = motion.ptr<float>(y);
        const float* dd = distance.ptr<float>(y);
        for (int x = 0; x < motion.cols; x += 2) {
          if (std::abs(dd[x]) > band || std::abs(m[x]) < 0.5f) continue;
          count += 1;
          agree += (m[x] > 0) == (dd[x] > 0);
        }
      }
      const double accuracy = count > 0 ? agree / count : 0;
      motion_weight *= std::max(0.0, std::min(1.0, (accuracy - 0.6) / 0.3));
    }
    cv::Rect r = cv::boundingRect(lp.covered | warped);
    if (!strokes.empty()) r |= cv::boundingRect(strokes == kForeground);
    r &= cv::Rect(0, 0, image.cols, image.rows);
    cv::Mat fx(r.size(), CV_8UC1, cv::Scalar(kFree));
    fx.setTo(kForeground, (lp.covered(r) == 0) & (warped(r) > 0));
    fx.setTo(kBackground, (lp.covered(r) == 0) & (warped(r) == 0));
    if (!strokes.empty()) {
      fx.setTo(kForeground, strokes(r) == kForeground);
      fx.setTo(kBackground, strokes(r) == kBackground);
    }
    cv::Mat prob = lp.probability(r);
    double gain = o.shape_gain;
    const double knot_scale = std::max(image.cols, image.rows) / 480.0;
    for (int attempt = 0; attempt < 2; ++attempt) {
      cv::Mat log_odds(r.size(), CV_32F);
      if (fusion) {
        for (int y = 0; y < r.height; ++y) {
          const float* dd = distance.ptr<float>(r.y + y) + r.x;
          const float* c = lp.colour.ptr<float>(r.y + y) + r.x;
          float* l = log_odds.ptr<float>(y);
          for (int x = 0; x < r.width; ++x)
            l[x] = static_cast<float>(gain * shape_log_odds(dd[x] / knot_scale) + o.colour_weight * c[x]);
        }
      } else
      {
      for (int y = 0; y < r.height; ++y) {
        const float* p = prob.ptr<float>(y);
        float* l = log_odds.ptr<float>(y);
        for (int x = 0; x < r.width; ++x) {
          const float q = std::min(0.999f, std::max(0.001f, p[x]));
          l[x] = static_cast<float>(o.colour_weight * std::log(q / (1 - q)));
        }
      }
      }
      if (!motion.empty()) log_odds += motion_weight * motion(r);
      if (o.global_weight > 0)
        log_odds += o.global_weight *
                    colour_log_odds(image, r, key_models.foreground, key_models.background, kColourLimit);
      const cv::Mat cut = graph_cut(image(r), log_odds, fx, o.smoothness);
      if (const char* dbg = std::getenv("S3O_SEG_DEBUG")) {  // TEMPORARY
        static int counter = 0;
        cv::Mat vis(image.size(), CV_8UC3, cv::Scalar(0, 0, 0)), lo8;
        log_odds.convertTo(lo8, CV_8U, 255 / 16.0, 127.5);
        cv::Mat lo3; cv::cvtColor(lo8, lo3, cv::COLOR_GRAY2BGR);
        lo3.copyTo(vis(r));
        vis.setTo(cv::Scalar(0, 0, 255), [&] { cv::Mat e; cv::Mat f = cv::Mat::zeros(image.size(), CV_8U); fx.copyTo(f(r)); return f == kForeground; }());
        vis.setTo(cv::Scalar(255, 0, 0), [&] { cv::Mat f = cv::Mat::zeros(image.size(), CV_8U); fx.copyTo(f(r)); cv::Mat g = f == kBackground; g(r) &= 255; cv::Mat o = cv::Mat::zeros(image.size(), CV_8U); o(r).setTo(255, fx == kBackground); return o; }());
        std::vector<std::vector<cv::Point>> cs;
        cv::Mat c8 = cv::Mat::zeros(image.size(), CV_8U); cut.copyTo(c8(r));
        cv::findContours(c8, cs, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
        cv::drawContours(vis, cs, -1, cv::Scalar(0, 255, 0), 1);
        cv::findContours(warped.clone(), cs, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
        cv::drawContours(vis, cs, -1, cv::Scalar(0, 255, 255), 1);
        cv::Mat both; cv::hconcat(image, vis, both);
        char n[256]; std::snprintf(n, sizeof n, "%s/%04d_%d.png", dbg, counter++, attempt);
        cv::imwrite(n, both);
      }
      result = cv::Mat::zeros(image.size(), CV_8UC1);
      cut.copyTo(result(r));
      const double ratio = cv::countNonZero(result) / static_cast<double>(warped_area);
      if (o.max_area_change <= 0 ||
          (ratio <= 1 + o.max_area_change && ratio >= 1 / (1 + o.max_area_change)))
        break;
      if (stats) ++stats->retries;
      if (attempt == 0) {
        // The area jumped: lean on the warped shape.
        gain *= 2;
        cv::Mat w;
        warped(r).convertTo(w, CV_32F, 1.0 / 255);
        prob = 0.5 * (prob + w);
      } else {
        result = warped.clone();
        if (stats) stats->fell_back = true;
      }
    }
  } else if (o.method == "grabcut") {
    cv::Mat gc(roi.size(), CV_8UC1);
    for (int y = 0; y < gc.rows; ++y) {
      const float* dd = d.ptr<float>(y);
      const uchar* f = fixed.ptr<uchar>(y);
      uchar* g = gc.ptr<uchar>(y);
      for (int x = 0; x < gc.cols; ++x)
        g[x] = f[x] == kForeground ? cv::GC_FGD
             : f[x] == kBackground ? cv::GC_BGD
             : dd[x] > 0 ? cv::GC_PR_FGD : cv::GC_PR_BGD;
    }
    cv::Mat bgd, fgd;
    cv::theRNG() = cv::RNG(seed);
    cv::grabCut(crop, gc, cv::Rect(), bgd, fgd, 2, cv::GC_INIT_WITH_MASK);
    result = cv::Mat::zeros(image.size(), CV_8UC1);
    result(roi).setTo(255, gc & 1);
  } else {
    const cv::Mat colour = colour_log_odds(image, roi, models.foreground, models.background,
                                           kColourLimit);
    double softness = std::max(0.5, o.shape_softness * size);
    for (int attempt = 0; attempt < 3; ++attempt) {
      cv::Mat shape = d * (1.0 / softness);
      if (!valid.empty()) {
        // Where the flow is unreliable the warped outline may be wrong: trust it less.
        cv::Mat weak = valid(roi) == 0;
        cv::Mat scaled = shape * 0.3;
        scaled.copyTo(shape, weak);
      }
      cv::Mat log_odds = shape + o.colour_weight * colour;
      cv::Mat cut = graph_cut(crop, log_odds, fixed, o.smoothness);
      result = cv::Mat::zeros(image.size(), CV_8UC1);
      cut.copyTo(result(roi));
      const double area = cv::countNonZero(result);
      const double ratio = area / warped_area;
      if (o.max_area_change <= 0 ||
          (ratio <= 1 + o.max_area_change && ratio >= 1 / (1 + o.max_area_change)))
        break;
      // The area jumped: the colour model is fooled; lean on the shape.
      if (stats) ++stats->retries;
      softness *= 0.5;
      if (attempt == 2) {
        result = warped.clone();
        if (stats) stats->fell_back = true;
      }
    }
  }
  clean_segment(result, warped, 0.01 * warped_area, o.min_piece * warped_area);
  if (o.reach > 0) keep_near_largest(result, o.reach * size);
  if (!strokes.empty()) {
    result.setTo(255, strokes == kForeground);
    result.setTo(0, strokes == kBackground);
  }
  return result;
}

}  // namespace

void SegmentationOptions::Check() const {
  require(std::isfinite(box_x0) && std::isfinite(box_y0) && std::isfinite(box_x1) &&
              std::isfinite(box_y1),
          "the box (--box X0,Y0,X1,Y1) must be four numbers");
  require(box_x1 > box_x0 && box_y1 > box_y0,
          "the box " + box_text(*this) +
              " covers nothing: give its top-left corner first, then its bottom-right one "
              "(--box X0,Y0,X1,Y1 with X1 > X0 and Y1 > Y0)");
  require(box_frame >= 0, "the box frame (--box-frame) must be 0 or more, not " +
                              std::to_string(box_frame));
  for (size_t i = 0; i < strokes.size(); ++i) {
    const auto& s = strokes[i];
    const std::string which = "stroke " + std::to_string(i + 1);
    require(!s.points.empty(), which + " has no points");
    require(s.frame >= 0, which + " is on frame " + std::to_string(s.frame) +
                              "; frames are numbered from 0");
    require(std::isfinite(s.radius) && s.radius > 0, which + " needs a positive radius");
    for (const auto& p : s.points)
      require(std::isfinite(p.x) && std::isfinite(p.y), which + " has a point that is not a number");
  }
  require(working_size == 0 || (working_size >= 64 && working_size <= 8192),
          "the working size must be 0 (original) or between 64 and 8192 pixels, not " +
              std::to_string(working_size));
  flow.Check();
  require(method == "fusion" || method == "snapcut" || method == "graphcut" || method == "grabcut",
          "unknown segmentation method '" + method + "'; choose snapcut, graphcut or grabcut");
  require(motion_weight >= 0 && std::isfinite(motion_weight), "the motion weight must not be negative");
  require(global_weight >= 0 && std::isfinite(global_weight), "the global colour weight must not be negative");
  require(window > 0 && window <= 2, "the window radius must be in (0, 2] of the subject's size");
  require(sigma_min > 0 && std::isfinite(sigma_min), "the smallest shape-prior width must be positive");
  require(confidence_cutoff >= 0 && confidence_cutoff < 1, "the colour-confidence cutoff must be in [0, 1)");
  require(grabcut_iterations >= 1 && grabcut_iterations <= 50,
          "the GrabCut iterations must be between 1 and 50");
  require(colour_components >= 1 && colour_components <= 20,
          "the colour components must be between 1 and 20");
  require(band > 0 && band <= 2, "the uncertain band must be in (0, 2] of the subject's size");
  require(shape_softness > 0 && shape_softness <= 1,
          "the shape softness must be in (0, 1] of the subject's size");
  require(colour_weight >= 0 && std::isfinite(colour_weight), "the colour weight must not be negative");
  require(smoothness >= 0 && std::isfinite(smoothness), "the smoothness must not be negative");
  require(keyframe_weight >= 0 && keyframe_weight <= 1, "the keyframe weight must be in [0, 1]");
  require(background_ring >= 0 && std::isfinite(background_ring),
          "the background ring must not be negative");
  require(max_area_change >= 0 && std::isfinite(max_area_change),
          "the largest area change per frame must not be negative (0 = no cap)");
}

void SegmentationOptions::CheckAgainst(cv::Size size, int num_frames) const {
  Check();
  const std::string frame_text = std::to_string(size.width) + "x" + std::to_string(size.height);
  require(box_x0 >= 0 && box_y0 >= 0 && box_x1 <= size.width && box_y1 <= size.height,
          "the box " + box_text(*this) + " reaches outside the " + frame_text +
              " frame; give corners between 0,0 and " + std::to_string(size.width) + "," +
              std::to_string(size.height));
  require(box_frame < num_frames,
          "the box is on frame " + std::to_string(box_frame) + " but the footage has " +
              std::to_string(num_frames) + " frames (0 to " + std::to_string(num_frames - 1) + ")");
  for (size_t i = 0; i < strokes.size(); ++i) {
    const auto& s = strokes[i];
    const std::string which = "stroke " + std::to_string(i + 1);
    require(s.frame < num_frames, which + " is on frame " + std::to_string(s.frame) +
                                      " but the footage has " + std::to_string(num_frames) +
                                      " frames (0 to " + std::to_string(num_frames - 1) + ")");
    for (const auto& p : s.points)
      require(p.x >= 0 && p.y >= 0 && p.x <= size.width && p.y <= size.height,
              which + " has the point " + number(p.x) + "," + number(p.y) + " outside the " +
                  frame_text + " frame");
  }
}

namespace {

// The options in working pixels, after checking them against the footage.
Plan make_plan(const std::vector<cv::Mat>& frames, cv::Size original_size,
               const SegmentationOptions& o) {
  require(!frames.empty(), "there are no frames to segment");
  const int T = static_cast<int>(frames.size());
  o.CheckAgainst(original_size, T);
  const cv::Size size = frames[0].size();
  for (const auto& f : frames) CV_Assert(f.type() == CV_8UC3 && f.size() == size);
  Plan plan;
  plan.scale = original_size.width > 0 ? static_cast<double>(size.width) / original_size.width : 1;
  const int x0 = static_cast<int>(std::floor(o.box_x0 * plan.scale));
  const int y0 = static_cast<int>(std::floor(o.box_y0 * plan.scale));
  const int x1 = static_cast<int>(std::ceil(o.box_x1 * plan.scale));
  const int y1 = static_cast<int>(std::ceil(o.box_y1 * plan.scale));
  plan.box = cv::Rect(x0, y0, std::max(1, x1 - x0), std::max(1, y1 - y0)) &
             cv::Rect(0, 0, size.width, size.height);
  require(plan.box.area() > 0, "the box " + box_text(o) + " covers nothing at the working resolution");
  plan.strokes.resize(T);
  for (int t = 0; t < T; ++t) plan.strokes[t] = stroke_map(o.strokes, t, size, plan.scale);
  return plan;
}

std::vector<cv::Mat> propagate(const std::vector<cv::Mat>& frames, const Plan& plan, int k,
                               const cv::Mat& key_mask, const SegmentationOptions& o,
                               const Progress& progress, double begin) {
  const int T = static_cast<int>(frames.size());
  std::vector<cv::Mat> masks(T);
  masks[k] = key_mask > 127;
  const Models key = fit_models(frames[k], masks[k], o, o.seed + 2);
  std::atomic<int> done{0};
  auto report = [&](int t) {
    const int n = ++done;
    progress.report(kPhase, begin + (1 - begin) * n / T,
                    "segmented frame " + std::to_string(t) + " (" + std::to_string(n) + "/" +
                        std::to_string(T) + ")");
  };
  report(k);

  // Both directions from the marked frame, each frame from its neighbour nearer the mark.
  for (const int step : {+1, -1}) {
    Models models = key;
    int t = k + step;
    while (t >= 0 && t < T) {
      // The flows of the next chunk of frames, in parallel.
      std::vector<int> chunk;
      for (int u = t; u >= 0 && u < T && static_cast<int>(chunk.size()) < kFlowChunk; u += step)
        chunk.push_back(u);
      const int n = static_cast<int>(chunk.size());
      std::vector<cv::Mat> pull(n), valid(n);
      std::mutex error_mutex;
      std::exception_ptr error;
      cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& r) {
        for (int i = r.start; i < r.end; ++i) {
          try {
            progress.check();
            const int u = chunk[i];
            pull[i] = compute_flow(frames[u], frames[u - step], o.flow);
            if (o.flow_consistency) {
              const cv::Mat push = compute_flow(frames[u - step], frames[u], o.flow);
              valid[i] = consistency_mask(pull[i], push, o.flow);
            }
          } catch (...) {
            std::lock_guard<std::mutex> lock(error_mutex);
            if (!error) error = std::current_exception();
          }
        }
      });
      if (error) std::rethrow_exception(error);
      for (int i = 0; i < n; ++i) {
        progress.check();
        const int u = chunk[i];
        const uint64_t seed = o.seed + 1000003ull * static_cast<uint64_t>(u + 1);
        masks[u] = propagate_step(frames[u - step], frames[u], masks[u - step], pull[i], valid[i], plan.strokes[u],
                                  models, key, o, seed, nullptr);

        if (o.method != "grabcut" && cv::countNonZero(masks[u]) > 0) {
          const Models now = fit_models(frames[u], masks[u], o, seed);
          models.foreground = mix_colour_models(key.foreground, now.foreground, o.keyframe_weight);
          models.background = mix_colour_models(key.background, now.background, o.keyframe_weight);
        }
        report(u);
      }
      t = chunk.back() + step;
    }
  }
  progress.report(kPhase, 1, "segmented " + std::to_string(T) + " frames");
  return masks;
}

}  // namespace

std::vector<cv::Mat> segment_video(const std::vector<cv::Mat>& frames, cv::Size original_size,
                                   const SegmentationOptions& o, const Progress& progress) {
  const Plan plan = make_plan(frames, original_size, o);
  const int k = o.box_frame;
  progress.report(kPhase, 0, "segmenting the marked frame " + std::to_string(k));
  const cv::Mat key = o.box_method == "iterated"
                          ? segment_box_iterated(frames, plan, k, o, progress)
                          : segment_marked_frame(frames[k], plan, k, o, progress);
  return propagate(frames, plan, k, key, o, progress, 0.05);
}

std::vector<cv::Mat> propagate_masks(const std::vector<cv::Mat>& frames, cv::Size original_size,
                                     int key_frame, const cv::Mat& key_mask,
                                     const SegmentationOptions& options, const Progress& progress) {
  SegmentationOptions o = options;
  // The box is not used: make it the whole frame so it passes the checks.
  o.box_x0 = o.box_y0 = 0;
  o.box_x1 = original_size.width;
  o.box_y1 = original_size.height;
  o.box_frame = key_frame;
  const Plan plan = make_plan(frames, original_size, o);
  require(key_mask.type() == CV_8UC1 && key_mask.size() == frames[0].size(),
          "the key mask must be a single-channel image of the working frames' size");
  require(cv::countNonZero(key_mask) > 0, "the key mask of frame " + std::to_string(key_frame) +
                                              " is empty");
  return propagate(frames, plan, key_frame, key_mask, o, progress, 0);
}

cv::Mat mask_to_original(const cv::Mat& working_mask, cv::Size original_size) {
  CV_Assert(working_mask.type() == CV_8UC1);
  if (working_mask.size() == original_size) return working_mask > 127;
  cv::Mat soft, big;
  working_mask.convertTo(soft, CV_32F, 1.0 / 255);
  cv::resize(soft, big, original_size, 0, 0, cv::INTER_LINEAR);
  return big >= 0.5f;
}

MaskResult make_masks(const std::string& footage_path, const SegmentationOptions& options,
                      const Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  options.Check();
  FrameSequence seq = read_frames(footage_path, options.working_size, {}, progress.sub(0, 0.05));
  MaskResult out;
  out.original_size = seq.original_size;
  out.working_size = seq.working_size;
  out.scale = seq.scale;
  out.frame_names = seq.frame_names;
  out.working_masks = segment_video(seq.frames, seq.original_size, options, progress.sub(0.05, 0.98));
  seq.frames.clear();
  out.masks.resize(out.working_masks.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(out.masks.size())), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i)
      out.masks[i] = mask_to_original(out.working_masks[i], out.original_size);
  });
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  progress.report(kPhase, 1, "made " + std::to_string(out.masks.size()) + " masks");
  return out;
}

void write_mask_folder(const std::string& folder, const std::vector<cv::Mat>& masks) {
  require(!masks.empty(), "there are no masks to write to " + folder);
  AtomicFolder out(folder);
  for (size_t i = 0; i < masks.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%05d.png", static_cast<int>(i));
    const cv::Mat m = masks[i] > 127;
    if (!cv::imwrite(out.file(name), m))
      throw Error("cannot write the mask " + out.file(name) + " (is the disk full?)");
  }
  out.commit();
}

std::string segmentation_fingerprint(const SegmentationOptions& o) {
  nlohmann::json j;
  j["box"] = {o.box_x0, o.box_y0, o.box_x1, o.box_y1};
  j["box_frame"] = o.box_frame;
  nlohmann::json strokes = nlohmann::json::array();
  for (const auto& s : o.strokes) {
    nlohmann::json points = nlohmann::json::array();
    for (const auto& p : s.points) points.push_back({p.x, p.y});
    strokes.push_back({{"frame", s.frame}, {"points", points}, {"foreground", s.foreground},
                       {"radius", s.radius}});
  }
  j["strokes"] = strokes;
  j["working_size"] = o.working_size;
  j["flow"] = {o.flow.method, o.flow.dis_preset, o.flow.fb_alpha, o.flow.fb_beta};
  j["method"] = o.method;
  j["grabcut_iterations"] = o.grabcut_iterations;
  j["colour_components"] = o.colour_components;
  j["band"] = o.band;
  j["shape_softness"] = o.shape_softness;
  j["colour_weight"] = o.colour_weight;
  j["smoothness"] = o.smoothness;
  j["keyframe_weight"] = o.keyframe_weight;
  j["background_ring"] = o.background_ring;
  j["max_area_change"] = o.max_area_change;
  j["flow_consistency"] = o.flow_consistency;
  j["window"] = o.window;
  j["reach"] = o.reach;
  j["box_method"] = {o.box_motion_mode, o.box_seed, o.box_method, o.box_background_components, o.box_motion_weight, o.box_smoothness, o.box_colour_limit};
  j["min_piece"] = o.min_piece;
  j["shape_gain"] = o.shape_gain;
  j["global_weight"] = o.global_weight;
  j["motion_weight"] = o.motion_weight;
  j["trust"] = o.trust;
  j["motion_mode"] = o.motion_mode;
  j["motion_adaptive"] = o.motion_adaptive;
  j["sigma_min"] = o.sigma_min;
  j["confidence_cutoff"] = o.confidence_cutoff;
  j["seed"] = o.seed;
  return j.dump();
}

}  // namespace s3o
