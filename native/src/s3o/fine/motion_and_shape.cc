#include "s3o/fine/motion_and_shape.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include <opencv2/core/utility.hpp>

#include "s3o/core/error.h"
#include "s3o/core/threads.h"
#include "s3o/fine/hypotheses.h"
#include "s3o/fine/observations.h"
#include "s3o/fine/vertex_colours.h"
#include "s3o/render/silhouette.h"

namespace s3o {

TrackingOptions FineOptions::default_tracking() {
  TrackingOptions t;
  t.energy = default_energy();
  t.energy.texture = 0;     // EnergyOptions::texture: the joint solve's only
  t.energy.limb_plane = 0;  // EnergyOptions::limb_plane: likewise
  return t;
}

EnergyOptions FineOptions::default_energy() {
  EnergyOptions e;
  e.laplacian_of_displacement = true;
  // The silhouette and flow terms each pull their own vertex; at 1 they folded the surface
  // (libby: 20 % of the rest shape's edges turned over 90 degrees, breakdance 14 %), at 8 the
  // mesh stays smooth (1.5 % and 0.9 %) for about the same fit (docs/BENCHMARKS.md, laplacian
  // section: its table is every clip at 1).
  e.laplacian = 8.0;
  e.symmetry = 0.3;
  e.displacement = 0.01;
  // The edges' rigidity couples the rotations of neighbouring bones only near the joints;
  // a sixteenth of them per frame pair (turning with the frame) is plenty, and they were
  // most of the residuals.
  e.rigidity_stride = 16;
  // Faces stretched across a gap of the mask (a web of skin between two legs) have every
  // vertex inside it; their centroids are pulled in. Weaker than the coarse fit's and with
  // a margin: at full weight on every fringe face it thinned the shape (rendered creature:
  // Chamfer 3.0 -> 5.3).
  e.outside_faces = 0.3;
  e.outside_face_margin = 3.0;
  // The colours the canonical frame shows hold each vertex to its place on the subject
  // across the clip, where the flow between neighbours lets it slide (docs/BENCHMARKS.md:
  // dog PCK-T over three mesh sizes 74.8 -> 76.9).
  e.texture = 10.0;
  // The mirrored limbs bend in the body's plane of symmetry (EnergyOptions::limb_plane).
  e.limb_plane = 15.0;
  return e;
}

void FineOptions::Check() const {
  tracking.Check();
  require(epochs >= 1 && epochs <= 100, "fine.epochs must be between 1 and 100");
  require(warmup_epochs >= 0 && warmup_epochs <= epochs, "fine.warmup_epochs must be between 0 and fine.epochs");
  require(rounds >= 1 && rounds <= 100, "fine.rounds must be between 1 and 100");
  require(motion_iterations >= 1 && motion_iterations <= 1000, "fine.motion_iterations must be between 1 and 1000");
  require(shape_iterations >= 1 && shape_iterations <= 1000, "fine.shape_iterations must be between 1 and 1000");
  require(resample_every >= 0, "fine.resample_every must be 0 (never) or more");
  require(threads >= 0, "fine.threads must be 0 (all cores) or more");
  resample.Check();
  energy.Check();
}

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The state's silhouette IoU against the masks: the mean over the usable frames and that
// of frame c. Frames render independently, so they are spread over OpenCV's threads.
FineStage fit_iou(const FitState& state, const Observations& obs, int c, const std::string& name) {
  const int T = state.num_frames();
  const PinholeCamera camera = state.current_camera();
  std::vector<double> iou(T, -1.0);
  cv::parallel_for_(cv::Range(0, T), [&](const cv::Range& range) {
    for (int t = range.start; t < range.end; ++t)
      if (obs.frames[t].usable) {
        const Eigen::MatrixXd posed = state.posed(t);
        cv::Mat silhouette = cv::Mat::zeros(camera.height, camera.width, CV_8UC1);
        if (posed.allFinite()) render_silhouette(posed, state.faces, camera, &silhouette);
        iou[t] = silhouette_iou(silhouette, obs.frames[t].mask);
      }
  });
  FineStage stage{name, 0, std::max(0.0, iou[c])};
  int usable = 0;
  for (double v : iou)
    if (v >= 0) stage.mean_iou += v, ++usable;
  stage.mean_iou = usable > 0 ? stage.mean_iou / usable : 0.0;
  return stage;
}

// The mean flow error of frame_agreement over the frames with flow from the one before
// (0 when no frame has). Frames are spread over OpenCV's threads and summed in order.
double mean_flow_error(const FitState& state, const Observations& obs,
                       const std::shared_ptr<const RayDevice>& device) {
  const int T = state.num_frames();
  std::vector<double> error(T, -1.0);
  cv::parallel_for_(cv::Range(1, std::max(1, T)), [&](const cv::Range& range) {
    for (int t = range.start; t < range.end; ++t)
      if (obs.has_flow(t - 1) && obs.frames[t].usable) {
        const Agreement a = frame_agreement(state, obs, t, t - 1, 10.0, device);
        if (a.flow_points > 0) error[t] = a.flow_error;
      }
  });
  double sum = 0;
  int n = 0;
  for (double e : error)
    if (e >= 0) sum += e, ++n;
  return n > 0 ? sum / n : 0.0;
}

bool same_joints(const Skeleton& a, const Skeleton& b) {
  if (a.size() != b.size()) return false;
  for (int i = 0; i < a.size(); ++i)
    if (a.bones[i].parent != b.bones[i].parent || a.bones[i].head != b.bones[i].head ||
        a.bones[i].tail != b.bones[i].tail)
      return false;
  return true;
}

}  // namespace

ArticulatedModel fit_motion_and_shape(const ArticulatedModel& coarse, const Footage& footage, const Flow& flow,
                                      const FineOptions& options, const Progress& progress, FineReport* report_out) {
  options.Check();
  coarse.Check();
  const int T = footage.num_frames();
  if (coarse.num_frames() != T)
    throw InputError("the coarse model has " + std::to_string(coarse.num_frames()) + " poses for " +
                     std::to_string(T) + " frames");
  if (coarse.camera.width != footage.working_size.width || coarse.camera.height != footage.working_size.height)
    throw InputError("the coarse model's camera is not at the footage's working resolution");
  FineReport report;
  const int threads = resolve_threads(options.threads);
  ProgressClock clock(progress, "fine");
  clock.tick(0.0, "preparing the observations", true);
  const bool texture = options.energy.texture > 0 || options.tracking.energy.texture > 0;
  const Observations obs = make_observations(footage, flow, 1e-4, texture);
  const int c = coarse.canonical_frame;
  if (!obs.frames[c].usable)
    throw InputError("the mask of the canonical frame " + std::to_string(c) + " is empty or too small to fit to");
  const double lambda = options.energy.rigidity_lambda;
  FitState state = make_fit_state(coarse, lambda);
  auto device = std::make_shared<const RayDevice>();
  // The colours are those the canonical frame shows: there the pose is the coarse fit's,
  // the best known. They are taken again whenever the mesh or the skin changes.
  auto colour = [&]() {
    if (texture) estimate_vertex_colours(state, obs, {c}, device);
  };
  colour();

  auto record = [&](const std::string& name) { report.stages.push_back(fit_iou(state, obs, c, name)); };

  // 1. Initialisation: outwards from the canonical frame.
  auto t0 = std::chrono::steady_clock::now();
  for (int t = 0; t < T; ++t)
    if (t != c) state.poses[t] = state.poses[c];
  record("start");
  TrackingOptions tracking = options.tracking;
  tracking.threads = threads;
  const double tracked = 0.3;
  const TrackingReport tr = track_frames(state, obs, c, c, tracking, &clock, 0.01, tracked, device);
  report.hypotheses_tried = tr.hypotheses_tried;
  report.hypotheses_taken = tr.hypotheses_taken;
  report.retrievals_tried = tr.retrievals_tried;
  report.retrievals_taken = tr.retrievals_taken;
  report.tracking_seconds = seconds_since(t0);
  record("tracked");

  // 2. The joint solve.
  t0 = std::chrono::steady_clock::now();
  std::vector<int> all(T);
  for (int t = 0; t < T; ++t) all[t] = t;
  const int steps = options.epochs * options.rounds;
  int step = 0;
  for (int epoch = 0; epoch < options.epochs; ++epoch) {
    const bool shape = epoch >= options.warmup_epochs;
    for (int round = 0; round < options.rounds; ++round, ++step) {
      const double b = tracked + (1 - tracked) * step / steps;
      const double e = tracked + (1 - tracked) * (step + 1) / steps;
      const double mid = shape ? 0.5 * (b + e) : e;
      const std::string what = "epoch " + std::to_string(epoch + 1) +
                               (report.settled_after > 0 ? " (the last: the skeleton settled)"
                                                         : " of " + std::to_string(options.epochs));
      SolveRequest motion;
      motion.frames = all;
      motion.motion.assign(T, FrameMotion::kFull);
      motion.move_focal = options.move_focal;
      motion.offset = step;
      motion.max_iterations = options.motion_iterations;
      motion.threads = threads;
      clock.tick(b, what + ": motion");
      const SolveReport rm = solve_energy(state, obs, options.energy, motion, &clock, b, mid, device);
      report.render_seconds += rm.render_seconds;
      report.build_seconds += rm.build_seconds;
      report.solve_seconds += rm.solve_seconds;
      report.motion_residuals = rm.residual_blocks;
      if (shape) {
        SolveRequest s;
        s.frames = all;
        s.motion.assign(T, FrameMotion::kFixed);
        s.move_shape = true;
        s.offset = step;
        s.max_iterations = options.shape_iterations;
        s.threads = threads;
        clock.tick(mid, what + ": shape");
        const SolveReport rs = solve_energy(state, obs, options.energy, s, &clock, mid, e, device);
        report.render_seconds += rs.render_seconds;
        report.build_seconds += rs.build_seconds;
        report.solve_seconds += rs.solve_seconds;
        report.shape_residuals = rs.residual_blocks;
      }
    }
    const std::string number = std::to_string(epoch + 1);
    record("epoch " + number);
    report.epochs_run = epoch + 1;
    if (epoch + 1 == options.epochs || report.settled_after > 0) break;
    // Even resampling.
    if (shape && options.resample_every > 0 && (epoch + 1 - options.warmup_epochs) % options.resample_every == 0) {
      ResampleOptions ro = options.resample;
      if (ro.target_vertices == 0) ro.target_vertices = coarse.num_vertices();
      try {
        resample_state(state, ro, lambda);
        colour();
        ++report.resamplings;
        record("resampled " + number);
      } catch (const InputError&) {
        // A mesh that folded into something CGAL cannot remesh keeps its vertices; the
        // next resampling tries again.
      }
    }
    // The M-step.
    if (options.skeleton_update) {
      ArticulatedModel model = coarse;
      store_fit_state(state, &model);
      const Skeleton before = model.skeleton;
      const SkeletonStep step = options.skeleton_update(model, epoch);
      if (!step.model_changed || !step.skeleton_changed) report.settled_after = epoch + 1;
      if (step.model_changed) {
        model.Check();
        const RowMatrixX3d reference = state.reference;
        state = make_fit_state(model, lambda);
        if (reference.rows() == state.num_vertices()) state.reference = reference, state.refresh(lambda);
        colour();
        ++report.model_updates;
        if (!same_joints(before, model.skeleton)) ++report.skeleton_changes;
        record("M-step " + number);
      }
    }
  }
  report.joint_seconds = seconds_since(t0);

  ArticulatedModel out = coarse;
  store_fit_state(state, &out);
  out.Check();
  report.mean_iou = report.stages.back().mean_iou;
  report.mean_flow_error = mean_flow_error(state, obs, device);
  report.agreement = 100.0 * (1.0 - report.mean_iou) + report.mean_flow_error;
  if (report_out) *report_out = report;
  clock.tick(1.0, "mean IoU " + std::to_string(report.mean_iou), true);
  return out;
}

}  // namespace s3o
