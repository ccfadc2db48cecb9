#include "s3o/fine/tracking.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "s3o/core/error.h"

namespace s3o {

void RetrievalOptions::Check() const {
  require(candidates >= 0 && candidates <= 100, "tracking.retrieval.candidates must be between 0 and 100");
  require(below_iou >= 0 && below_iou <= 1, "tracking.retrieval.below_iou must be between 0 and 1");
  require(margin >= 0 && std::isfinite(margin), "tracking.retrieval.margin must be 0 or more");
  require(exclude_within >= 0, "tracking.retrieval.exclude_within must be 0 or more");
}

void TrackingOptions::Check() const {
  require(rounds >= 1 && rounds <= 100, "tracking.rounds must be between 1 and 100");
  require(iterations >= 1 && iterations <= 1000, "tracking.iterations must be between 1 and 1000");
  require(hypothesis_rounds >= 1 && hypothesis_rounds <= rounds,
          "tracking.hypothesis_rounds must be between 1 and tracking.rounds");
  require(threads >= 1, "tracking.threads must be at least 1");
  hypothesis.Check();
  retrieval.Check();
  energy.Check();
}

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  return v[m];
}

}  // namespace

Eigen::Vector3d flow_shift(const FitState& state, const Observations& obs, int t, int from,
                           const std::shared_ptr<const RayDevice>& device) {
  const bool forward = from == t - 1 && obs.has_flow(from);
  const bool backward = from == t + 1 && obs.has_flow(t);
  if (!forward && !backward) return Eigen::Vector3d::Zero();
  const FrameRender f = render_frame(state, from, true, device);
  const PairObservation& p = obs.pairs[forward ? from : t];
  const cv::Mat& flow = forward ? *p.forward : *p.backward;
  const cv::Mat& valid = forward ? p.forward_valid : p.backward_valid;
  const cv::Mat& mask = obs.frames[from].mask;
  std::vector<double> du, dv, z;
  for (int n = 0; n < static_cast<int>(f.visible.size()); ++n) {
    if (!f.visible[n] || !f.in_front[n]) continue;
    const double u = f.uv(n, 0), v = f.uv(n, 1);
    const int iu = static_cast<int>(std::floor(u)), iv = static_cast<int>(std::floor(v));
    if (iu < 0 || iv < 0 || iu >= flow.cols || iv >= flow.rows) continue;
    if (valid.at<uint8_t>(iv, iu) == 0 || (!mask.empty() && mask.at<uint8_t>(iv, iu) == 0)) continue;
    const cv::Vec2f fl = flow.at<cv::Vec2f>(iv, iu);
    du.push_back(fl[0]);
    dv.push_back(fl[1]);
    z.push_back(f.posed(n, 2));
  }
  if (du.size() < 10) return Eigen::Vector3d::Zero();
  const PinholeCamera camera = state.current_camera();
  const double depth = median(z);
  if (!(depth > 0) || !(camera.fx > 0) || !(camera.fy > 0)) return Eigen::Vector3d::Zero();
  return Eigen::Vector3d(median(du) * depth / camera.fx, median(dv) * depth / camera.fy, 0.0);
}

SolveReport solve_frame(FitState& state, const Observations& obs, int t, int from,
                        const TrackingOptions& options, int rounds, ProgressClock* clock,
                        const std::shared_ptr<const RayDevice>& device) {
  const int T = state.num_frames();
  SolveRequest request;
  request.frames = {t};
  if (from >= 0 && from < T) {
    request.frames.push_back(from);
    const int beyond = from + (from - t);
    if (beyond >= 0 && beyond < T) request.frames.push_back(beyond);
  }
  request.motion.assign(T, FrameMotion::kFixed);
  request.motion[t] = options.bones ? FrameMotion::kFull : FrameMotion::kRoot;
  request.flow = options.flow;
  request.max_iterations = options.iterations;
  request.threads = options.threads;
  SolveReport report;
  for (int r = 0; r < rounds; ++r) {
    request.offset = t + r;
    report = solve_energy(state, obs, options.energy, request, nullptr, 0, 1, device);
    if (clock) clock->progress().check();  // the caller reports
    if (!report.solved) break;
  }
  return report;
}

void track_frame(FitState& state, const Observations& obs, int t, int from, const TrackingOptions& options,
                 TrackingReport* report, ProgressClock* clock, const std::shared_ptr<const RayDevice>& device) {
  TrackingReport scratch;
  if (report == nullptr) report = &scratch;
  const bool usable = obs.frames[t].usable;
  const int first_rounds = options.hypotheses && usable ? options.hypothesis_rounds : options.rounds;
  solve_frame(state, obs, t, from, options, first_rounds, clock, device);
  int done = first_rounds;
  if (options.hypotheses && usable) {
    Agreement best = frame_agreement(state, obs, t, from, 10.0, device);
    const bool ambiguous = options.hypothesis.always || best.iou < options.hypothesis.retry_iou ||
                           limbs_overlap(state, t, options.hypothesis.overlap);
    if (ambiguous) {
      ++report->hypotheses_tried;
      const std::vector<Hypothesis> candidates = pose_hypotheses(state, state.poses[t], options.hypothesis);
      FramePose best_pose = state.poses[t];
      bool replaced = false;
      for (size_t h = 1; h < candidates.size(); ++h) {
        state.poses[t] = candidates[h].pose;
        solve_frame(state, obs, t, from, options, options.hypothesis_rounds, clock, device);
        const Agreement a = frame_agreement(state, obs, t, from, 10.0, device);
        if (a.score + options.hypothesis.margin < best.score) {
          best = a;
          best_pose = state.poses[t];
          replaced = true;
        }
      }
      state.poses[t] = best_pose;
      if (replaced) ++report->hypotheses_taken;
    }
  }
  if (done < options.rounds) solve_frame(state, obs, t, from, options, options.rounds - done, clock, device);
}

bool retrieve_frame(FitState& state, const Observations& obs, int t, int from,
                    const std::vector<SilhouetteShape>& shapes, const std::vector<uint8_t>& known,
                    const TrackingOptions& options, TrackingReport* report, ProgressClock* clock,
                    const std::shared_ptr<const RayDevice>& device) {
  const RetrievalOptions& r = options.retrieval;
  if (r.candidates <= 0 || !obs.frames[t].usable) return false;
  // The IoU alone decides whether to retrieve (no render of the neighbour for the flow): most
  // frames fit well enough and stop here.
  if (frame_agreement(state, obs, t, -1, 10.0, device).iou >= r.below_iou) return false;
  const std::vector<int> candidates = similar_frames(shapes, known, t, r.candidates, r.exclude_within);
  if (candidates.empty()) return false;
  Agreement best = frame_agreement(state, obs, t, from, 10.0, device);
  if (report) ++report->retrievals_tried;
  const PinholeCamera camera = state.current_camera();
  FramePose best_pose = state.poses[t];
  bool taken = false;
  for (int s : candidates) {
    state.poses[t] = pose_at_silhouette(state.poses[s], camera, shapes[s], shapes[t]);
    // Tied to the neighbour (its flow and the smoothness), as every tracked frame: a pose
    // from elsewhere in the clip must also agree with how the subject moved into this
    // frame. Solved alone, the candidates fitted the silhouettes better and the keypoints
    // worse.
    solve_frame(state, obs, t, from, options, options.rounds, clock, device);
    const Agreement a = frame_agreement(state, obs, t, from, 10.0, device);
    if (a.score + r.margin < best.score) {
      best = a;
      best_pose = state.poses[t];
      taken = true;
    }
  }
  state.poses[t] = best_pose;
  if (taken && report) ++report->retrievals_taken;
  return taken;
}

TrackingReport track_frames(FitState& state, const Observations& obs, int first, int last,
                            const TrackingOptions& options, ProgressClock* clock, double begin, double end,
                            const std::shared_ptr<const RayDevice>& device) {
  options.Check();
  const int T = state.num_frames();
  if (!(0 <= first && first <= last && last < T))
    throw InputError("the known frames [" + std::to_string(first) + ", " + std::to_string(last) +
                     "] are not in the clip");
  TrackingReport report;
  std::vector<std::pair<int, int>> order;  // (frame, from)
  for (int t = last + 1; t < T; ++t) order.emplace_back(t, t - 1);
  for (int t = first - 1; t >= 0; --t) order.emplace_back(t, t + 1);
  const int total = static_cast<int>(order.size());
  std::vector<uint8_t> known(T, 0);
  for (int t = first; t <= last; ++t) known[t] = 1;
  std::vector<SilhouetteShape> shapes;
  if (options.retrieval.candidates > 0) {
    shapes.resize(T);
    for (int t = 0; t < T; ++t)
      if (obs.frames[t].usable) shapes[t] = silhouette_shape(obs.frames[t].mask);
  }
  for (int i = 0; i < total; ++i) {
    const auto [t, from] = order[i];
    if (clock)
      clock->tick(begin + (end - begin) * i / std::max(1, total),
                  "tracking frame " + std::to_string(t + 1) + " of " + std::to_string(T));
    state.poses[t] = state.poses[from];
    if (options.flow_shift) state.poses[t].translation += flow_shift(state, obs, t, from, device);
    track_frame(state, obs, t, from, options, &report, clock, device);
    known[t] = 1;
    if (!shapes.empty()) retrieve_frame(state, obs, t, from, shapes, known, options, &report, clock, device);
    ++report.frames;
  }
  if (clock) clock->tick(end, "tracked " + std::to_string(report.frames) + " frames", true);
  return report;
}

}  // namespace s3o
