#include "s3o/segmentation/segmentation.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <mutex>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/segmentation/background_model.h"
#include "s3o/segmentation/box_segmentation.h"
#include "s3o/segmentation/colour_model.h"
#include "s3o/segmentation/frames.h"
#include "s3o/segmentation/graph_cut.h"
#include "s3o/segmentation/propagation.h"
#include "s3o/segmentation/recovery.h"
#include "s3o/segmentation/strokes.h"

namespace s3o {

namespace {

constexpr const char* kPhase = "masks";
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

std::string frames_text(int n) {
  return std::to_string(n) + (n == 1 ? " frame (0)" : " frames (0 to " + std::to_string(n - 1) + ")");
}

// The user's strokes of one frame rasterised at the working resolution (CutLabel per
// pixel; later strokes win), or empty when the frame has none.
cv::Mat stroke_map(const std::vector<MaskStroke>& strokes, int frame, cv::Size size, double scale) {
  cv::Mat map;
  for (const auto& s : strokes) {
    if (s.frame != frame) continue;
    if (map.empty()) map = cv::Mat::zeros(size, CV_8UC1);
    const int thickness = std::max(1, static_cast<int>(std::lround(2 * s.radius * scale)));
    const uchar label = s.foreground ? kCutSubject : kCutBackground;
    // Continuous coordinates: the pixel holding point (x, y) is (floor x, floor y).
    auto at = [scale, size](const cv::Point2d& p) {
      return cv::Point(std::min(size.width - 1, static_cast<int>(std::floor(p.x * scale))),
                       std::min(size.height - 1, static_cast<int>(std::floor(p.y * scale))));
    };
    if (s.points.size() == 1) {
      cv::circle(map, at(s.points[0]), std::max(0, thickness / 2), label, cv::FILLED);
    } else {
      for (size_t i = 1; i < s.points.size(); ++i)
        cv::line(map, at(s.points[i - 1]), at(s.points[i]), label, thickness);
    }
  }
  return map;
}

// The options in working pixels.
struct Plan {
  double scale = 1;
  cv::Rect box;                  // working pixels, inside the frame
  std::vector<cv::Mat> strokes;  // per frame: stroke_map or empty
  BackgroundModel background;    // the still camera's background when it sees the subject, or empty
};

Plan make_plan(const std::vector<cv::Mat>& frames, cv::Size original_size,
               const SegmentationOptions& o, const Progress& progress) {
  require(!frames.empty(), "there are no frames to segment");
  const int T = static_cast<int>(frames.size());
  o.CheckAgainst(original_size, T);
  const cv::Size size = frames[0].size();
  for (const auto& f : frames)
    require(f.type() == CV_8UC3 && f.size() == size,
            "every frame to segment must be a colour image of one size");
  Plan plan;
  plan.scale = static_cast<double>(size.width) / original_size.width;
  const int x0 = static_cast<int>(std::floor(o.box_x0 * plan.scale));
  const int y0 = static_cast<int>(std::floor(o.box_y0 * plan.scale));
  const int x1 = static_cast<int>(std::ceil(o.box_x1 * plan.scale));
  const int y1 = static_cast<int>(std::ceil(o.box_y1 * plan.scale));
  plan.box = cv::Rect(x0, y0, std::max(1, x1 - x0), std::max(1, y1 - y0)) &
             cv::Rect(0, 0, size.width, size.height);
  require(plan.box.area() > 0, "the box " + box_text(o) + " covers nothing at the working resolution");
  plan.strokes.resize(T);
  for (int t = 0; t < T; ++t) plan.strokes[t] = stroke_map(o.strokes, t, size, plan.scale);
  if (o.background_weight > 0 || o.box_background_weight > 0)
    plan.background = still_background(frames, o.flow, {}, progress);
  return plan;
}

// Carries `key_mask` of frame k to every other frame, both ways. Progress from `begin` to 1,
// each frame reported as "segmented frame t", or as "<leg> (i/T)" when `leg` is given.
std::vector<cv::Mat> propagate(const std::vector<cv::Mat>& frames, const Plan& plan, int k,
                               const cv::Mat& key_mask, const SegmentationOptions& o,
                               const Progress& progress, double begin,
                               const std::string& leg = "") {
  const int T = static_cast<int>(frames.size());
  std::vector<cv::Mat> masks(T);
  masks[k] = key_mask > 127;
  const ColourModels key =
      fit_colour_models(frames[k], masks[k], o.colour_components, o.background_ring *
                        std::sqrt(std::max(1, cv::countNonZero(masks[k]))), o.seed + 2);
  int done = 0;
  auto report = [&](int t) {
    ++done;
    const std::string count = " (" + std::to_string(done) + "/" + std::to_string(T) + ")";
    progress.report(kPhase, begin + (1 - begin) * done / T,
                    leg.empty() ? "segmented frame " + std::to_string(t) + count : leg + count);
  };
  report(k);

  RedetectOptions ro;
  ro.motion_weight = o.recover_motion_weight;
  ro.bias = o.recover_bias;
  ro.smoothness = o.smoothness;
  EmergedOptions eo;
  eo.min_evidence = o.emerge_evidence;
  eo.reach = o.emerge_reach;
  for (const int step : {+1, -1}) {
    ColourModels running = key;
    LossTracker loss(o.lost_fraction, 8);
    loss.update(cv::countNonZero(masks[k]));
    // Where the subject was last seen whole, and how fast it went (pixels per frame).
    cv::Rect last_box = cv::boundingRect(masks[k]);
    cv::Point2d velocity(0, 0);
    cv::Point2d last_centre(last_box.x + 0.5 * last_box.width, last_box.y + 0.5 * last_box.height);
    int lost_frames = 0, stuck = 0;
    std::vector<double> recent_areas;  // of the last 8 frames, as propagated
    int t = k + step;
    while (t >= 0 && t < T) {
      // The flows of the next chunk of frames, in parallel; each task writes its own slot,
      // and exceptions cannot cross OpenCV's pool: keep the first and rethrow it here.
      std::vector<int> chunk;
      for (int u = t; u >= 0 && u < T && static_cast<int>(chunk.size()) < kFlowChunk; u += step)
        chunk.push_back(u);
      const int n = static_cast<int>(chunk.size());
      std::vector<cv::Mat> pull(n), valid(n);
      std::mutex error_mutex;
      std::exception_ptr error;
      const bool consistency = o.flow_consistency && o.method == "snapcut";
      cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& r) {
        for (int i = r.start; i < r.end; ++i) {
          try {
            progress.check();
            const int u = chunk[i];
            pull[i] = compute_flow(frames[u], frames[u - step], o.flow);
            if (consistency) {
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
        PropagationInput in;
        in.previous_image = frames[u - step];
        in.previous_mask = masks[u - step];
        in.image = frames[u];
        in.pull = pull[i];
        in.valid = valid[i];
        in.strokes = plan.strokes[u];
        in.running = running;
        in.key = key;
        in.background = plan.background;
        bool kept_warped = false;
        masks[u] = propagate_step(in, o, seed, &kept_warped);
        int area = cv::countNonZero(masks[u]);
        const bool was_lost = loss.lost();
        stuck = kept_warped ? stuck + 1 : 0;
        // Lost (the area collapsed): search again around where the subject was last seen,
        // moved on at its last speed, the search growing with the frames since.
        // Stuck (the cap kept the warped mask twice running: the evidence no longer sees the
        // subject there): search too, lest the cap lock in a subject that is gone.
        const bool lost = o.recover && loss.update(area);
        recent_areas.push_back(area);
        if (recent_areas.size() > 8) recent_areas.erase(recent_areas.begin());
        if (o.recover && (lost || stuck >= 2)) {
          ++lost_frames;
          const double reference = lost ? loss.reference_area() : std::max(1, area);
          const double sz = std::sqrt(reference);
          const double m = o.recover_search * sz + 4.0 * lost_frames;
          const cv::Point2d c = last_centre + velocity * lost_frames;
          const cv::Rect region(static_cast<int>(c.x - 0.5 * last_box.width - m),
                                static_cast<int>(c.y - 0.5 * last_box.height - m),
                                static_cast<int>(last_box.width + 2 * m),
                                static_cast<int>(last_box.height + 2 * m));
          const cv::Mat found =
              redetect_subject(frames[u], pull[i], masks[u], key, reference, ro, region);
          if (!found.empty()) {
            masks[u] = found;
            apply_strokes(masks[u], plan.strokes[u]);
            area = cv::countNonZero(found);
            loss.found(area);
            lost_frames = 0;
            stuck = 0;
          }
        }
        // Shrinking (a part gone behind an occluder): look beside the mask for the part
        // that came out on the far side.
        const double recent_largest = *std::max_element(recent_areas.begin(), recent_areas.end());
        const double reference =
            loss.lost() ? std::max(recent_largest, loss.reference_area()) : recent_largest;
        if (o.recover && o.emerge_evidence > 0 && area > 0 && area < o.emerge_below * reference) {
          const double m = o.recover_search * std::sqrt(reference);
          const cv::Rect b = cv::boundingRect(masks[u]);
          const cv::Rect region(static_cast<int>(b.x - m), static_cast<int>(b.y - m),
                                static_cast<int>(b.width + 2 * m), static_cast<int>(b.height + 2 * m));
          const cv::Mat parts =
              emerged_parts(frames[u], pull[i], masks[u], key, reference, ro, eo, region);
          if (cv::countNonZero(parts) > 0) {
            masks[u] |= parts;
            apply_strokes(masks[u], plan.strokes[u]);
            area = cv::countNonZero(masks[u]);
          }
        }
        if (!loss.lost() && stuck < 2) lost_frames = 0;
        if (!loss.lost() && stuck == 0 && area > 0) {
          const cv::Rect b = cv::boundingRect(masks[u]);
          const cv::Point2d centre(b.x + 0.5 * b.width, b.y + 0.5 * b.height);
          if (!was_lost) velocity = 0.7 * velocity + 0.3 * (centre - last_centre);
          last_box = b;
          last_centre = centre;
        }
        if (o.method != "grabcut" && area > 0) {
          const ColourModels now = fit_colour_models(
              frames[u], masks[u], o.colour_components, o.background_ring * std::sqrt(area), seed);
          running = mix_colour_models(key, now, o.keyframe_weight);
        }
        pull[i].release();
        report(u);
      }
      t = chunk.back() + step;
    }
  }
  if (leg.empty()) progress.report(kPhase, 1, "segmented " + std::to_string(T) + " frames");
  return masks;
}

// IoU of two masks (CV_8UC1); 0 when both are empty.
double overlap(const cv::Mat& a, const cv::Mat& b) {
  return cv::countNonZero(a & b) / std::max(1.0, static_cast<double>(cv::countNonZero(a | b)));
}

// The frames from `from` to `to` (inclusive, either way) and the plan for them.
struct Leg {
  std::vector<cv::Mat> frames;
  Plan plan;
};
Leg leg_of(const std::vector<cv::Mat>& frames, const Plan& plan, int from, int to) {
  Leg leg;
  leg.plan = plan;
  leg.plan.strokes.clear();
  for (int u = from, step = to >= from ? 1 : -1;; u += step) {
    leg.frames.push_back(frames[u]);
    leg.plan.strokes.push_back(plan.strokes[u]);
    if (u == to) break;
  }
  return leg;
}

// The marked frame's mask checked by a round trip: carried `round_trip` frames away (on,
// or back when the footage ends first) and back again. A subject split by a post on the
// marked frame loses its smaller side to the box segmentation (libby's dog, its tail),
// and one the cut took clutter with comes back without it once it has moved clear, the
// windows having learned the clutter's colours as background. But a round trip may also
// lose parts the footage does not hold well (a shaded belly, dark trousers), so the
// returned mask is taken only when it overlaps the box's by `round_trip_overlap` (the
// same subject) and stands out more from the rest of the box in motion against the
// background, the test that chose among the box segmentation's restarts, by
// `round_trip_margin`: a round trip also drops legs planted on the ground, which move as
// the background does, and the mask without them stands out a little more.
cv::Mat round_trip(const std::vector<cv::Mat>& frames, const Plan& plan, int k,
                   const cv::Mat& key, const SegmentationOptions& o, const cv::Mat& motion,
                   const Progress& progress) {
  const int T = static_cast<int>(frames.size());
  int end = std::min(T - 1, k + o.round_trip);
  if (end == k) end = std::max(0, k - o.round_trip);
  if (o.round_trip == 0 || end == k || motion.empty()) return key;
  const Leg on = leg_of(frames, plan, k, end), back = leg_of(frames, plan, end, k);
  const cv::Mat far = propagate(on.frames, on.plan, 0, key, o, progress.sub(0, 0.5), 0,
                                "checking the marked frame's mask: to frame " + std::to_string(end)).back();
  const cv::Mat home = propagate(back.frames, back.plan, 0, far, o, progress.sub(0.5, 1), 0,
                                 "checking the marked frame's mask: back to frame " + std::to_string(k)).back();
  if (overlap(home, key) < o.round_trip_overlap) return key;
  return motion_contrast(motion, home, plan.box) > motion_contrast(motion, key, plan.box) + o.round_trip_margin
             ? home
             : key;
}

// A second pass from the far end of the footage: propagation grows a mask badly where
// the subject shows more of itself than on the marked frame (dog turning, its flank
// coming into view, is left with the half it showed), but shrinks it well. So the far
// end is segmented afresh, in the box of its propagated mask grown by `second_pass_grow`
// of its size, carried back to the marked frame, and on every frame where the two masks
// overlap by `second_pass_overlap` (the same subject) the second pass's is kept when its
// subject moves more against the rest of their box by `second_pass_margin` (the test of
// the marked frame's restarts, made on every frame, so with a margin against its noise).
void second_pass(const std::vector<cv::Mat>& frames, const Plan& plan, int k,
                 const SegmentationOptions& o, const BoxSegmentationOptions& b,
                 std::vector<cv::Mat>* masks, const Progress& progress) {
  const int T = static_cast<int>(frames.size());
  const int e = k > T - 1 - k ? 0 : T - 1;
  const cv::Mat& far = (*masks)[e];
  if (std::abs(e - k) < 2 || cv::countNonZero(far) == 0) return;
  const cv::Rect r = cv::boundingRect(far);
  const int gx = static_cast<int>(std::lround(o.second_pass_grow * r.width));
  const int gy = static_cast<int>(std::lround(o.second_pass_grow * r.height));
  const cv::Rect box = cv::Rect(r.x - gx, r.y - gy, r.width + 2 * gx, r.height + 2 * gy) &
                       cv::Rect(0, 0, frames[0].cols, frames[0].rows);
  progress.report(kPhase, 0, "a second pass from frame " + std::to_string(e) + ": segmenting it afresh");
  cv::Mat start = segment_box(frames, e, box, plan.strokes[e], b, progress, plan.background);
  if (overlap(start, far) < o.second_pass_overlap) return;
  if (o.round_trip > 0) {
    Plan at_e = plan;
    at_e.box = box;
    start = round_trip(frames, at_e, e, start, o, box_motion(frames, e, box, b, progress),
                       progress.sub(0.05, 0.15));
  }
  const Leg leg = leg_of(frames, plan, e, k);
  const auto back = propagate(leg.frames, leg.plan, 0, start, o, progress.sub(0.15, 0.8), 0,
                              "a second pass from frame " + std::to_string(e));
  // Judge every frame but the marked one, in parallel (each writes its own slot).
  const int n = std::abs(e - k), step = k > e ? 1 : -1;
  std::vector<char> take(n, 0);
  std::mutex error_mutex;
  std::exception_ptr error;
  cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      try {
        progress.check();
        const cv::Mat& f = (*masks)[e + step * i];
        const cv::Mat& g = back[i];
        if (cv::countNonZero(f) == 0 || cv::countNonZero(g) == 0 || overlap(f, g) < o.second_pass_overlap)
          continue;
        const cv::Rect u = cv::boundingRect(f | g);
        const cv::Mat motion = box_motion(frames, e + step * i, u, b);
        take[i] = !motion.empty() &&
                  motion_contrast(motion, g, u) > motion_contrast(motion, f, u) + o.second_pass_margin;
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
      }
    }
  });
  if (error) std::rethrow_exception(error);
  int taken = 0;
  for (int i = 0; i < n; ++i)
    if (take[i]) (*masks)[e + step * i] = back[i], ++taken;
  progress.report(kPhase, 1, "a second pass from frame " + std::to_string(e) + ": kept on " +
                                 std::to_string(taken) + " of " + std::to_string(n) + " frames");
}

}  // namespace

void SegmentationOptions::Check() const {
  require(std::isfinite(box_x0) && std::isfinite(box_y0) && std::isfinite(box_x1) &&
              std::isfinite(box_y1),
          "the box (--box X0,Y0,X1,Y1) must be four numbers");
  require(box_x1 > box_x0 && box_y1 > box_y0,
          "the box " + box_text(*this) +
              " covers nothing: give its top-left corner, then its bottom-right one "
              "(--box X0,Y0,X1,Y1 with X1 > X0 and Y1 > Y0)");
  require(box_frame >= 0,
          "the box frame (--box-frame) must be 0 or more, not " + std::to_string(box_frame));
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
  require(box_method == "iterated" || box_method == "grabcut",
          "unknown box segmentation method '" + box_method + "'; choose iterated or grabcut");
  require(box_iterations >= 1 && box_iterations <= 50,
          "the box iterations must be between 1 and 50");
  require(box_background_components >= 1 && box_background_components <= 20,
          "the box background components must be between 1 and 20");
  require(box_seed >= 0 && box_seed <= 1, "the box seed fraction must be in [0, 1]");
  require(box_motion_weight >= 0 && std::isfinite(box_motion_weight),
          "the box motion weight must not be negative");
  require(box_smoothness >= 0 && std::isfinite(box_smoothness),
          "the box smoothness must not be negative");
  require(box_background_bands >= 0 && box_background_bands <= 64,
          "the box background bands must be between 0 (off) and 64");
  require(box_restarts >= 1 && box_restarts <= 64,
          "the box restarts must be between 1 and 64");
  require(method == "fusion" || method == "snapcut" || method == "grabcut",
          "unknown segmentation method '" + method + "'; choose fusion, snapcut or grabcut");
  require(window > 0 && window <= 2, "the window radius must be in (0, 2] of the subject's size");
  require(colour_components >= 1 && colour_components <= 20,
          "the colour components must be between 1 and 20");
  auto weight = [](double w, const std::string& name) {
    require(w >= 0 && std::isfinite(w), "the " + name + " must not be negative");
  };
  weight(colour_weight, "colour weight");
  weight(global_weight, "global colour weight");
  weight(motion_weight, "motion weight");
  weight(motion_outlier, "motion outlier distance");
  require(motion_stray >= 0 && motion_stray <= 1, "the motion stray fraction must be in [0, 1]");
  require(lost_fraction > 0 && lost_fraction < 1,
          "the lost fraction (of the recent area below which the subject counts as lost) "
          "must be in (0, 1)");
  require(recover_search >= 0 && recover_search <= 10 && std::isfinite(recover_search),
          "the recovery search must be between 0 and 10 times the subject's size");
  weight(recover_motion_weight, "recovery motion weight");
  require(emerge_evidence >= 0 && std::isfinite(emerge_evidence),
          "the evidence of a part seen again beside an occluder must not be negative (0 = off)");
  require(emerge_reach > 0 && emerge_reach <= 10,
          "the reach of a part seen again beside an occluder must be in (0, 10] of the subject's size");
  require(emerge_below > 0 && emerge_below <= 1,
          "the area fraction below which parts seen again beside an occluder are sought must be in (0, 1]");
  require(std::isfinite(recover_bias), "the recovery bias must be a number");
  require(round_trip >= 0 && round_trip <= 1000,
          "the round trip must be between 0 (off) and 1000 frames, not " + std::to_string(round_trip));
  require(round_trip_overlap >= 0 && round_trip_overlap <= 1,
          "the round trip's least overlap with the box's mask must be in [0, 1]");
  require(round_trip_margin >= 0 && std::isfinite(round_trip_margin),
          "the round trip's margin in motion must be a number of at least 0");
  require(second_pass_grow >= 0 && second_pass_grow <= 2 && std::isfinite(second_pass_grow),
          "the second pass's growth of the far end's box must be in [0, 2] of its size");
  require(second_pass_margin >= 0 && std::isfinite(second_pass_margin),
          "the second pass's margin of motion contrast must not be negative");
  require(second_pass_overlap >= 0 && second_pass_overlap <= 1,
          "the second pass's least overlap with the first pass's masks must be in [0, 1]");
  weight(shape_gain, "shape gain");
  weight(background_weight, "background subtraction weight");
  weight(box_background_weight, "box background subtraction weight");
  weight(smoothness, "smoothness");
  weight(background_ring, "background ring");
  weight(reach, "reach");
  weight(min_piece, "smallest new piece");
  weight(max_area_change, "largest area change per frame (0 = no cap)");
  require(keyframe_weight >= 0 && keyframe_weight <= 1, "the keyframe weight must be in [0, 1]");
  require(window_anchor >= 0 && window_anchor < 1,
          "the window anchor (weight of the global subject colours in each window) must be in [0, 1)");
  require(band > 0 && band <= 2, "the uncertain band must be in (0, 2] of the subject's size");
  require(sigma_min > 0 && std::isfinite(sigma_min), "the smallest shape-prior width must be positive");
  require(confidence_cutoff >= 0 && confidence_cutoff < 1,
          "the colour-confidence cutoff must be in [0, 1)");
}

void SegmentationOptions::CheckAgainst(cv::Size size, int num_frames) const {
  Check();
  require(size.width > 0 && size.height > 0 && num_frames > 0, "the footage has no frames");
  const std::string frame = std::to_string(size.width) + "x" + std::to_string(size.height);
  require(box_x0 >= 0 && box_y0 >= 0 && box_x1 <= size.width && box_y1 <= size.height,
          "the box " + box_text(*this) + " reaches outside the " + frame +
              " frame; give corners between 0,0 and " + std::to_string(size.width) + "," +
              std::to_string(size.height));
  require(box_frame < num_frames, "the box is on frame " + std::to_string(box_frame) +
                                      " but the footage has " + frames_text(num_frames));
  for (size_t i = 0; i < strokes.size(); ++i) {
    const auto& s = strokes[i];
    const std::string which = "stroke " + std::to_string(i + 1);
    require(s.frame < num_frames, which + " is on frame " + std::to_string(s.frame) +
                                      " but the footage has " + frames_text(num_frames));
    for (const auto& p : s.points)
      require(p.x >= 0 && p.y >= 0 && p.x <= size.width && p.y <= size.height,
              which + " has the point " + number(p.x) + "," + number(p.y) + " outside the " +
                  frame + " frame");
  }
}

SegmentationOptions box_segmentation_options(const std::vector<double>& box, int box_frame,
                                             int working_size, const FlowOptions& flow) {
  require(box.size() == 4,
          "the box must be four numbers X0,Y0,X1,Y1 (pixels of the original frames)");
  SegmentationOptions o;
  o.box_x0 = box[0], o.box_y0 = box[1], o.box_x1 = box[2], o.box_y1 = box[3];
  o.box_frame = box_frame;
  o.working_size = working_size;
  o.flow = flow;
  o.Check();
  return o;
}

std::vector<cv::Mat> segment_video(const std::vector<cv::Mat>& frames, cv::Size original_size,
                                   const SegmentationOptions& o, const Progress& progress) {
  Plan plan = make_plan(frames, original_size, o, progress);
  const int k = o.box_frame;
  if (!sees_subject(plan.background, frames[k], plan.box)) plan.background = {};
  progress.report(kPhase, 0, "segmenting the marked frame " + std::to_string(k));
  BoxSegmentationOptions b;
  b.method = o.box_method;
  b.iterations = o.box_iterations;
  b.subject_components = o.colour_components;
  b.background_components = o.box_background_components;
  b.seed_fraction = o.box_seed;
  b.motion_weight = o.box_motion_weight;
  b.background_weight = o.box_background_weight;
  b.smoothness = o.box_smoothness;
  b.background_bands = o.box_background_bands;
  b.restarts = o.box_restarts;
  b.flow = o.flow;
  b.seed = o.seed;
  cv::Mat key = segment_box(frames, k, plan.box, plan.strokes[k], b, progress, plan.background);
  require(cv::countNonZero(key) > 0,
          "nothing in the box " + box_text(o) + " on frame " + std::to_string(k) +
              " stands out from its surroundings; draw the box around the subject or add a "
              "foreground stroke");
  if (o.round_trip > 0) {
    progress.report(kPhase, 0.05, "checking the marked frame's mask " + std::to_string(o.round_trip) +
                                      " frames away and back");
    key = round_trip(frames, plan, k, key, o, box_motion(frames, k, plan.box, b, progress),
                     progress.sub(0.05, 0.15));
  }
  // Progress: the marked frame to 0.05 (0.15 with the round trip), the propagation to 1
  // (to 0.6 with the second pass).
  const double end = o.second_pass ? 0.6 : 1.0;
  std::vector<cv::Mat> masks = propagate(frames, plan, k, key, o, progress.sub(0, end),
                                         (o.round_trip > 0 ? 0.15 : 0.05) / end);
  if (o.second_pass) {
    second_pass(frames, plan, k, o, b, &masks, progress.sub(end, 1));
    progress.report(kPhase, 1, "segmented " + std::to_string(masks.size()) + " frames");
  }
  return masks;
}

std::vector<cv::Mat> propagate_masks(const std::vector<cv::Mat>& frames, cv::Size original_size,
                                     int key_frame, const cv::Mat& key_mask,
                                     const SegmentationOptions& options, const Progress& progress) {
  SegmentationOptions o = options;
  // The box is not used: make it the whole frame so that it passes the checks.
  o.box_x0 = o.box_y0 = 0;
  o.box_x1 = original_size.width;
  o.box_y1 = original_size.height;
  o.box_frame = key_frame;
  Plan plan = make_plan(frames, original_size, o, progress);
  require(key_mask.type() == CV_8UC1 && key_mask.size() == frames[0].size(),
          "the key mask must be a single-channel image of the working frames' size");
  require(cv::countNonZero(key_mask) > 0,
          "the key mask of frame " + std::to_string(key_frame) + " is empty");
  if (!sees_subject(plan.background, frames[key_frame], cv::boundingRect(key_mask)))
    plan.background = {};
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
  out.working_masks = segment_video(seq.frames, seq.original_size, options, progress.sub(0.05, 0.97));
  seq.frames.clear();
  const int T = static_cast<int>(out.working_masks.size());
  out.masks.resize(T);
  cv::parallel_for_(cv::Range(0, T), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i)
      out.masks[i] = mask_to_original(out.working_masks[i], out.original_size);
  });
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  progress.report(kPhase, 1, "made " + std::to_string(T) + " masks");
  return out;
}

void write_mask_folder(const std::string& folder, const std::vector<cv::Mat>& masks,
                       const std::string& record) {
  require(!masks.empty(), "there are no masks to write to " + folder);
  AtomicFolder out(folder);
  for (size_t i = 0; i < masks.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%05d.png", static_cast<int>(i));
    CV_Assert(masks[i].type() == CV_8UC1);
    const cv::Mat m = masks[i] > 127;
    bool written = false;
    try {
      written = cv::imwrite(out.file(name), m);
    } catch (const cv::Exception&) {
      written = false;
    }
    if (!written) throw Error("cannot write the mask " + out.file(name) + " (is the disk full?)");
  }
  if (!record.empty()) write_text_atomic(out.file(".masks.json"), record);
  out.commit();
}

std::string segmentation_fingerprint(const SegmentationOptions& o) {
  nlohmann::json j;
  j["box"] = {o.box_x0, o.box_y0, o.box_x1, o.box_y1};
  j["box_frame"] = o.box_frame;
  j["strokes"] = strokes_to_json(o.strokes);
  j["working_size"] = o.working_size;
  j["flow"] = {o.flow.method, o.flow.dis_preset, o.flow.fb_alpha, o.flow.fb_beta};
  j["box_method"] = {o.box_method, o.box_iterations, o.box_background_components, o.box_seed,
                     o.box_motion_weight, o.box_smoothness, o.box_background_bands, o.box_restarts,
                     o.box_background_weight};
  j["method"] = o.method;
  j["knobs"] = {o.window, o.colour_components, o.colour_weight, o.global_weight, o.motion_weight,
                o.motion_outlier,
                o.shape_gain, o.smoothness, o.keyframe_weight, o.background_ring, o.reach,
                o.min_piece, o.max_area_change, o.band, o.sigma_min, o.confidence_cutoff,
                o.flow_consistency, o.motion_stray, o.window_anchor, o.background_weight};
  j["recover"] = {o.recover, o.lost_fraction, o.recover_search, o.recover_motion_weight,
                  o.recover_bias, o.emerge_evidence, o.emerge_reach, o.emerge_below};
  j["round_trip"] = {o.round_trip, o.round_trip_overlap, o.round_trip_margin};
  j["second_pass"] = {o.second_pass, o.second_pass_grow, o.second_pass_overlap, o.second_pass_margin};
  j["seed"] = o.seed;
  return j.dump();
}

}  // namespace s3o
