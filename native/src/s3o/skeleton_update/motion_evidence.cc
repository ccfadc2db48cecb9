#include "s3o/skeleton_update/motion_evidence.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>
#include <string>

#include "s3o/articulation/bone_motion.h"
#include "s3o/articulation/kinematics.h"
#include "s3o/articulation/skinning.h"
#include "s3o/core/error.h"
#include "s3o/energies/optical_flow.h"
#include "s3o/render/camera.h"
#include "s3o/render/ray_scene.h"

namespace s3o {

namespace {

bool pixel_set(const cv::Mat& image, double u, double v) {
  const double x = std::floor(u), y = std::floor(v);
  if (!(x >= 0 && y >= 0 && x < image.cols && y < image.rows)) return false;
  return image.at<uint8_t>(static_cast<int>(y), static_cast<int>(x)) != 0;
}

// 0: in neither group, 1: the head end of its dominant bone's part, 2: the tail end.
// Only the part's rigid core counts: near a joint the skinning blends two bones, and a
// model whose blend differs from the body's would show a length change that is not there.
std::vector<int> end_groups(const ArticulatedModel& model, const std::vector<int>& dominant,
                            const SkeletonUpdateOptions& options) {
  const double fraction = options.length_group_fraction;
  const int N = model.num_vertices(), B = model.skeleton.size();
  std::vector<int> group(N, 0);
  std::vector<std::vector<int>> part(B);
  for (int n = 0; n < N; ++n) part[dominant[n]].push_back(n);
  for (int b = 0; b < B; ++b) {
    std::vector<int> core;
    for (int n : part[b])
      if (model.weights(n, b) >= options.length_core_weight) core.push_back(n);
    if (static_cast<int>(core.size()) < 2 * options.min_group_vertices && !part[b].empty()) {
      // A bone that owns no vertex that firmly: its more firmly held half.
      std::vector<double> w;
      for (int n : part[b]) w.push_back(model.weights(n, b));
      std::nth_element(w.begin(), w.begin() + w.size() / 2, w.end());
      const double median = w[w.size() / 2];
      core.clear();
      for (int n : part[b])
        if (model.weights(n, b) >= median) core.push_back(n);
    }
    part[b] = core;
    if (part[b].empty()) continue;
    const Bone& bone = model.skeleton.bones[b];
    Eigen::Vector3d d = bone.tail - bone.head;
    // A bone without length: its Gaussian's main axis.
    if (!(d.norm() > 1e-12)) d = model.gaussians.orientations[b].row(0).transpose();
    d.normalize();
    std::vector<double> s(part[b].size());
    double lo = INFINITY, hi = -INFINITY;
    for (size_t k = 0; k < part[b].size(); ++k) {
      s[k] = (model.vertices.row(part[b][k]).transpose() - bone.head).dot(d);
      lo = std::min(lo, s[k]);
      hi = std::max(hi, s[k]);
    }
    const double range = hi - lo;
    if (!(range > 0)) continue;
    for (size_t k = 0; k < part[b].size(); ++k) {
      if (s[k] <= lo + fraction * range) group[part[b][k]] = 1;
      else if (s[k] >= hi - fraction * range) group[part[b][k]] = 2;
    }
  }
  return group;
}

}  // namespace

MotionEvidence measure_motion(const ArticulatedModel& model, const Footage& footage,
                              const Flow& flow, const SkeletonUpdateOptions& options,
                              const Progress& progress) {
  options.Check();
  model.Check();
  const int T = model.num_frames(), B = model.skeleton.size(), N = model.num_vertices();
  const int P = std::max(0, T - 1);
  const PinholeCamera& cam = model.camera;
  const cv::Size size(cam.width, cam.height);
  if (P > 0 && static_cast<int>(flow.forward.size()) != P)
    throw InputError("the optical flow has " + std::to_string(flow.forward.size()) +
                     " fields for " + std::to_string(T) + " frames; it needs one per pair of frames");
  if (options.reliable_flow_only && P > 0 && static_cast<int>(flow.forward_valid.size()) != P)
    throw InputError("the optical flow has no forward-backward masks for the skeleton update "
                     "(turn reliable_flow_only off to use all of it)");
  for (int t = 0; t < P; ++t) {
    if (flow.forward[t].type() != CV_32FC2 || flow.forward[t].size() != size)
      throw InputError("the optical flow of frame " + std::to_string(t) +
                       " does not match the model's camera size");
    if (options.reliable_flow_only &&
        (flow.forward_valid[t].type() != CV_8UC1 || flow.forward_valid[t].size() != size))
      throw InputError("the flow's forward-backward mask of frame " + std::to_string(t) +
                       " does not match the model's camera size");
  }
  const bool use_masks = !footage.masks.empty();
  if (use_masks) {
    if (static_cast<int>(footage.masks.size()) != T)
      throw InputError("the footage has " + std::to_string(footage.masks.size()) +
                       " masks for a model of " + std::to_string(T) + " frames");
    for (int t = 0; t < T; ++t)
      if (footage.masks[t].type() != CV_8UC1 || footage.masks[t].size() != size)
        throw InputError("the mask of frame " + std::to_string(t) +
                         " does not match the model's camera size");
  }

  MotionEvidence ev;
  ev.flow_x = Eigen::MatrixXd::Zero(P, B);
  ev.flow_y = Eigen::MatrixXd::Zero(P, B);
  ev.visible_weight = Eigen::MatrixXd::Zero(P, B);
  ev.length_log_ratio = Eigen::MatrixXd::Zero(P, B);
  ev.length_valid = Eigen::MatrixXi::Zero(P, B);
  ev.root_flow_x = Eigen::MatrixXd::Zero(P, B);
  ev.root_flow_y = Eigen::MatrixXd::Zero(P, B);
  ev.noise = Eigen::VectorXd::Zero(P);
  ev.total_weight = model.weights.colwise().sum().transpose();
  ev.measured.assign(B, 1);
  if (P == 0) return ev;

  const Eigen::MatrixXd& W = model.weights;
  const std::vector<int> dominant = dominant_bones(W);
  const std::vector<int> group = end_groups(model, dominant, options);
  auto device = std::make_shared<RayDevice>();
  Eigen::MatrixXd X0 = posed_vertices(model, 0), X1;
  // Motion parts: each vertex's candidate bones and the flow each fails to explain.
  std::vector<std::vector<int>> candidates;
  std::vector<std::vector<double>> part_cost;
  std::vector<int> part_frames;
  if (options.motion_parts) {
    std::vector<std::vector<int>> children(B);
    for (int b = 1; b < B; ++b) children[model.skeleton.bones[b].parent].push_back(b);
    candidates.resize(N);
    part_cost.resize(N);
    part_frames.assign(N, 0);
    for (int n = 0; n < N; ++n) {
      std::vector<int>& c = candidates[n];
      const int d = dominant[n];
      c.push_back(d);
      for (int b = 0; b < B; ++b)
        if (W(n, b) > 0 && b != d) c.push_back(b);
      if (model.skeleton.bones[d].parent >= 0) c.push_back(model.skeleton.bones[d].parent);
      c.insert(c.end(), children[d].begin(), children[d].end());
      std::sort(c.begin() + 1, c.end());
      c.erase(std::unique(c.begin() + 1, c.end()), c.end());
      c.erase(std::remove(c.begin() + 1, c.end(), d), c.end());
      part_cost[n].assign(c.size(), 0.0);
    }
  }
  for (int t = 0; t < P; ++t) {
    progress.report("skeleton_update", 0.5 * t / P, "measuring the bones' motion in the flow");
    X1 = posed_vertices(model, t + 1);
    const RayScene scene(X0, model.faces, device);
    const std::vector<uint8_t> visible = vertex_visibility(scene, cam, options.visibility);
    std::vector<uint8_t> front0, front1;
    const Eigen::MatrixXd uv0 = project_vertices(cam, X0, &front0);
    const Eigen::MatrixXd uv1 = project_vertices(cam, X1, &front1);
    std::vector<uint8_t> valid(N, 0);
    for (int n = 0; n < N; ++n) {
      if (!visible[n] || !front0[n] || !front1[n]) continue;
      const double u = uv0(n, 0), v = uv0(n, 1);
      if (!(u >= 0 && v >= 0 && u < cam.width && v < cam.height)) continue;
      if (use_masks && !pixel_set(footage.masks[t], u, v)) continue;
      if (options.reliable_flow_only && !pixel_set(flow.forward_valid[t], u, v)) continue;
      valid[n] = 1;
    }
    const Eigen::MatrixXd FS = surface_flow(flow.forward[t], uv0, valid);
    const Eigen::MatrixXd FB = bone_flow(W, FS, valid);
    ev.flow_x.row(t) = FB.col(0).transpose();
    ev.flow_y.row(t) = FB.col(1).transpose();
    for (int n = 0; n < N; ++n)
      if (valid[n]) ev.visible_weight.row(t) += W.row(n);

    // The flow each vertex would have if it moved with the root alone (the body's motion,
    // as the E-step fitted it), through eq. 2; and the flow's disagreement with the model's
    // own motion, the frame's noise level.
    const std::vector<Eigen::Matrix4d> G0 = bone_transforms(model.skeleton, model.poses[t]);
    const std::vector<Eigen::Matrix4d> G1 = bone_transforms(model.skeleton, model.poses[t + 1]);
    const Eigen::Matrix4d root_step = G1[0] * G0[0].inverse();  // rigid: always invertible
    Eigen::MatrixXd RS = Eigen::MatrixXd::Zero(N, 2);
    std::vector<double> residual;
    for (int n = 0; n < N; ++n) {
      if (!valid[n]) continue;
      Eigen::Vector2d r;
      if (project(cam, (root_step * X0.row(n).transpose().homogeneous()).head<3>(), &r))
        RS.row(n) = r.transpose() - uv0.row(n);
      residual.push_back((FS.row(n) - (uv1.row(n) - uv0.row(n))).norm());
    }
    const Eigen::MatrixXd RB = bone_flow(W, RS, valid);
    ev.root_flow_x.row(t) = RB.col(0).transpose();
    ev.root_flow_y.row(t) = RB.col(1).transpose();
    if (!residual.empty()) {
      std::nth_element(residual.begin(), residual.begin() + residual.size() / 2, residual.end());
      ev.noise[t] = residual[residual.size() / 2];
    }

    // Motion parts: the flow each candidate bone's own rigid step fails to explain, capped
    // so that a vertex where the flow failed counts as a miss for every bone alike. The
    // noise counts as a pixel at least: no flow is finer, and a model that already follows
    // the flow closely must not cap away the misses that tell its bones apart.
    if (options.motion_parts) {
      std::vector<Eigen::Matrix4d> step(B);
      for (int b = 0; b < B; ++b) step[b] = G1[b] * G0[b].inverse();
      const double cap = options.part_cap_noise * std::max(1.0, ev.noise[t]);
      for (int n = 0; n < N; ++n) {
        if (!valid[n]) continue;
        const Eigen::Vector4d x = X0.row(n).transpose().homogeneous();
        bool all = true;
        std::vector<double> cost(candidates[n].size());
        for (size_t k = 0; k < candidates[n].size() && all; ++k) {
          Eigen::Vector2d r;
          all = project(cam, (step[candidates[n][k]] * x).head<3>(), &r);
          cost[k] = std::min(cap, (FS.row(n).transpose() - (r - uv0.row(n).transpose())).norm());
        }
        if (!all) continue;
        for (size_t k = 0; k < cost.size(); ++k) part_cost[n][k] += cost[k];
        ++part_frames[n];
      }
    }

    // The end groups of each part: model positions now (p) and next (p'), tracked (q).
    // The end groups of each part: where the flow takes them (q, from the model's posed
    // positions p in frame t) and where the part's own rigid bone takes them (r in frame t,
    // r1 in frame t + 1: the model's prediction without the skinning's blending).
    struct Sums {
      Eigen::Vector2d p[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
      Eigen::Vector2d q[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
      Eigen::Vector2d r[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
      Eigen::Vector2d r1[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
      int count[2] = {0, 0};
      double speed = 0;
      int moving = 0;
    };
    std::vector<Sums> sums(B);
    for (int n = 0; n < N; ++n) {
      if (!valid[n]) continue;
      const int b = dominant[n];
      Sums& s = sums[b];
      s.speed += FS.row(n).norm();
      ++s.moving;
      if (group[n] == 0) continue;
      const Eigen::Vector4d x = model.vertices.row(n).transpose().homogeneous();
      Eigen::Vector2d r, r1;
      if (!project(cam, (G0[b] * x).head<3>(), &r) || !project(cam, (G1[b] * x).head<3>(), &r1))
        continue;
      const int g = group[n] - 1;
      s.p[g] += uv0.row(n).transpose();
      s.q[g] += (uv0.row(n) + FS.row(n)).transpose();
      s.r[g] += r;
      s.r1[g] += r1;
      ++s.count[g];
    }
    for (int b = 0; b < B; ++b) {
      const Sums& s = sums[b];
      if (s.count[0] < options.min_group_vertices || s.count[1] < options.min_group_vertices)
        continue;
      if (s.moving == 0 || s.speed / s.moving < options.min_motion) continue;  // still: no evidence
      auto length = [&](const Eigen::Vector2d* v) {
        return (v[1] / s.count[1] - v[0] / s.count[0]).norm();  // counts >= 1
      };
      const double len_p = length(s.p), len_q = length(s.q);
      const double len_r = length(s.r), len_r1 = length(s.r1);
      const double shortest = options.min_projected_length;
      if (!(len_p >= shortest && len_r >= shortest && len_r1 >= shortest && len_p > 0 &&
            len_r > 0 && len_q > 1e-9 * len_p))
        continue;
      // The part's change of length by the flow, over the change the rigid bone explains
      // (foreshortening).
      ev.length_log_ratio(t, b) = std::log(len_q / len_p) - std::log(len_r1 / len_r);
      ev.length_valid(t, b) = 1;
    }
    X0.swap(X1);
  }
  if (options.motion_parts) {
    ev.vertex_part.assign(N, -1);
    for (int n = 0; n < N; ++n) {
      if (part_frames[n] < options.min_evidence_frames) continue;
      const std::vector<double>& c = part_cost[n];
      const size_t best = std::min_element(c.begin(), c.end()) - c.begin();  // ties: dominant
      const bool better = (c[0] - c[best]) >= options.part_margin * part_frames[n];
      ev.vertex_part[n] = candidates[n][better ? best : 0];
    }
  }
  return ev;
}

MotionEvidence remap_evidence(const MotionEvidence& ev, const std::vector<int>& origin) {
  const int P = ev.num_pairs(), B = static_cast<int>(origin.size());
  MotionEvidence out;
  out.flow_x = Eigen::MatrixXd::Zero(P, B);
  out.flow_y = Eigen::MatrixXd::Zero(P, B);
  out.visible_weight = Eigen::MatrixXd::Zero(P, B);
  out.length_log_ratio = Eigen::MatrixXd::Zero(P, B);
  out.length_valid = Eigen::MatrixXi::Zero(P, B);
  out.root_flow_x = Eigen::MatrixXd::Zero(P, B);
  out.root_flow_y = Eigen::MatrixXd::Zero(P, B);
  out.noise = ev.noise;
  out.total_weight = Eigen::VectorXd::Zero(B);
  out.measured.assign(B, 0);
  for (int b = 0; b < B; ++b) {
    const int o = origin[b];
    if (o < 0 || o >= ev.num_bones() || !ev.measured[o]) continue;
    out.flow_x.col(b) = ev.flow_x.col(o);
    out.flow_y.col(b) = ev.flow_y.col(o);
    out.visible_weight.col(b) = ev.visible_weight.col(o);
    out.length_log_ratio.col(b) = ev.length_log_ratio.col(o);
    out.length_valid.col(b) = ev.length_valid.col(o);
    out.root_flow_x.col(b) = ev.root_flow_x.col(o);
    out.root_flow_y.col(b) = ev.root_flow_y.col(o);
    out.total_weight[b] = ev.total_weight[o];
    out.measured[b] = 1;
  }
  return out;
}

EdgeAgreement agreement_of(std::vector<double> cosines, double quantile,
                           std::vector<double> weights) {
  const size_t n = cosines.size();
  if (weights.empty()) weights.assign(n, 1.0);
  if (weights.size() != n) throw InputError("the frames' similarities and weights differ in number");
  for (double w : weights)
    if (!(std::isfinite(w) && w > 0)) throw InputError("a frame's similarity weight is not positive");
  // Sorted by cosine; ties keep the frames' order, so the result does not depend on the sort.
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t i, size_t j) { return cosines[i] < cosines[j]; });
  EdgeAgreement e;
  e.frames = static_cast<int>(n);
  e.cosines.resize(n);
  e.weights.resize(n);
  for (size_t k = 0; k < n; ++k) {
    e.cosines[k] = cosines[order[k]];
    e.weights[k] = weights[order[k]];
  }
  if (n == 0) return e;
  e.min_similarity = e.cosines.front();
  // The smallest cosine whose running weight, from the lowest, exceeds `quantile` of the
  // total: the quantile of the frames' distribution when each frame has its weight's share.
  const double total = std::accumulate(e.weights.begin(), e.weights.end(), 0.0);
  double run = 0;
  size_t k = 0;
  for (; k + 1 < n; ++k) {
    run += e.weights[k];
    if (run > quantile * total) break;
  }
  e.similarity = e.cosines[k];
  return e;
}

std::vector<EdgeAgreement> edge_agreement(const ArticulatedModel& model,
                                          const MotionEvidence& ev,
                                          const SkeletonUpdateOptions& options) {
  const int B = model.skeleton.size();
  if (ev.num_bones() != B) throw InputError("the motion evidence is for another skeleton");
  std::vector<EdgeAgreement> out;
  for (int c = 1; c < B; ++c) {
    EdgeAgreement e;
    e.child = c;
    e.parent = model.skeleton.bones[c].parent;
    const int p = e.parent;
    std::vector<double> cosines, weights;
    if (ev.measured[p] && ev.measured[c]) {
      for (int t = 0; t < ev.num_pairs(); ++t) {
        auto seen = [&](int b) {
          const double w = ev.visible_weight(t, b);
          return w >= options.min_visible_weight &&
                 w >= options.min_visible_fraction * ev.total_weight[b];
        };
        if (!seen(p) || !seen(c)) continue;
        // Mean flows of each bone's visible vertices (visible weight >= min_visible_weight > 0).
        const double wp = ev.visible_weight(t, p), wc = ev.visible_weight(t, c);
        Eigen::Vector2d a(ev.flow_x(t, p) / wp, ev.flow_y(t, p) / wp);
        Eigen::Vector2d b(ev.flow_x(t, c) / wc, ev.flow_y(t, c) / wc);
        if (std::max(a.norm(), b.norm()) < options.min_motion) continue;  // both still
        // What can be told from the flow's noise in this frame.
        const double gate = std::max(options.min_motion, options.motion_noise_factor * ev.noise[t]);
        if (options.merge_relative_to_root) {
          a -= Eigen::Vector2d(ev.root_flow_x(t, p) / wp, ev.root_flow_y(t, p) / wp);
          b -= Eigen::Vector2d(ev.root_flow_x(t, c) / wc, ev.root_flow_y(t, c) / wc);
          if (std::max(a.norm(), b.norm()) < gate) {
            cosines.push_back(1.0);  // both move with the body: together
            weights.push_back(1.0);
            continue;
          }
        } else if (std::max(a.norm(), b.norm()) < gate) {
          continue;  // no motion above the noise: no evidence
        }
        // One still and one moving is disagreement: its direction is the noise's.
        const double denom = a.norm() * b.norm();
        const double cosine = denom > 1e-300 ? std::clamp(a.dot(b) / denom, -1.0, 1.0) : 0.0;
        cosines.push_back(cosine);
        const double snr = std::max(a.norm(), b.norm()) / gate;  // >= 1 here
        weights.push_back(options.merge_weight_by_motion ? snr * snr : 1.0);
      }
    }
    EdgeAgreement a =
        agreement_of(std::move(cosines), options.merge_quantile, std::move(weights));
    a.child = e.child;
    a.parent = e.parent;
    out.push_back(std::move(a));
  }
  return out;
}

std::vector<LengthVariation> length_variation(const MotionEvidence& ev,
                                              const SkeletonUpdateOptions& options) {
  const double limit = options.length_step_limit;
  std::vector<LengthVariation> out(ev.num_bones());
  for (int b = 0; b < ev.num_bones(); ++b) {
    if (!ev.measured[b]) continue;
    double lambda = 0, lo = 0, hi = 0, rise = 0, fall = 0;
    for (int t = 0; t < ev.num_pairs(); ++t) {
      if (!ev.length_valid(t, b)) continue;
      lambda += std::clamp(ev.length_log_ratio(t, b), -limit, limit);
      rise = std::max(rise, lambda - lo);  // lo, hi: over the frames before
      fall = std::max(fall, hi - lambda);
      lo = std::min(lo, lambda);
      hi = std::max(hi, lambda);
      ++out[b].frames;
    }
    out[b].variation = std::expm1(std::min(rise, fall));
    out[b].range = std::expm1(hi - lo);
  }
  return out;
}

}  // namespace s3o
