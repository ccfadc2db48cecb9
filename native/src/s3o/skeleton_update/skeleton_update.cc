#include "s3o/skeleton_update/skeleton_update.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <numeric>

#include "s3o/articulation/skinning.h"
#include "s3o/core/error.h"
#include "s3o/skeleton_update/bone_shifting.h"
#include "s3o/skeleton_update/debug_pictures.h"
#include "s3o/skeleton_update/joint_positions.h"
#include "s3o/skeleton_update/refinement.h"
#include "s3o/skeleton_update/skeleton_edit.h"
#include "s3o/skeleton_update/upsample.h"

namespace s3o {

namespace {

// Where each bone of the current model came from in the model the call started with.
std::vector<int> compose(const std::vector<int>& so_far, const std::vector<int>& step) {
  std::vector<int> out(step.size(), -1);
  for (size_t b = 0; b < step.size(); ++b)
    if (step[b] >= 0 && step[b] < static_cast<int>(so_far.size())) out[b] = so_far[step[b]];
  return out;
}

bool same_structure(const Skeleton& a, const Skeleton& b) {
  if (a.size() != b.size()) return false;
  for (int i = 0; i < a.size(); ++i)
    if (a.bones[i].parent != b.bones[i].parent || a.bones[i].name != b.bones[i].name) return false;
  return true;
}

nlohmann::json change_json(const PoseChange& c) { return {{"max", c.max}, {"rms", c.rms}}; }

}  // namespace

nlohmann::json SkeletonUpdateResult::summary() const {
  nlohmann::json edges = nlohmann::json::array(), lengths = nlohmann::json::array();
  auto name = [&](int b) {
    return b >= 0 && b < static_cast<int>(names_before.size()) ? names_before[b] : std::to_string(b);
  };
  for (const EdgeAgreement& e : agreement)
    edges.push_back({{"parent", name(e.parent)}, {"child", name(e.child)},
                     {"similarity", e.frames > 0 ? e.similarity : 0.0},
                     {"min_similarity", e.frames > 0 ? e.min_similarity : 0.0},
                     {"frames", e.frames}});
  for (size_t b = 0; b < length.size(); ++b)
    lengths.push_back({{"bone", name(static_cast<int>(b))}, {"variation", length[b].variation},
                       {"range", length[b].range}, {"frames", length[b].frames}});
  return {{"changed", changed},
          {"model_changed", model_changed},
          {"structure_changed", structure_changed},
          {"max_joint_shift", max_joint_shift},
          {"bones_before", bones_before},
          {"bones_after", bones_after},
          {"changes", changes},
          {"edges", edges},
          {"length_variation", lengths},
          {"pose_change_carried", change_json(pose_change_carried)},
          {"pose_change", change_json(pose_change)},
          {"history", history.to_json()},
          {"seconds", seconds}};
}

SkeletonUpdateResult skeleton_update(const ArticulatedModel& model, const Footage& footage,
                                     const Flow& flow, const SkeletonUpdateOptions& options,
                                     const Progress& progress) {
  return skeleton_update(model, footage, flow, SkeletonHistory{}, options, progress);
}

SkeletonUpdateResult skeleton_update(const ArticulatedModel& model, const Footage& footage,
                                     const Flow& flow, const SkeletonHistory& history,
                                     const SkeletonUpdateOptions& options,
                                     const Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  options.Check();
  model.Check();
  const int T = model.num_frames();
  if (footage.num_frames() > 0 && footage.num_frames() != T)
    throw InputError("the footage has " + std::to_string(footage.num_frames()) +
                     " frames and the model " + std::to_string(T));
  SkeletonUpdateResult result;
  result.history = history;
  result.bones_before = model.skeleton.size();
  for (const Bone& b : model.skeleton.bones) result.names_before.push_back(b.name);
  progress.report("skeleton_update", 0, "updating the skeleton");
  const std::vector<Eigen::MatrixXd> target = posed_frames(model);

  // The evidence of the model as the E-step left it (the flow was fitted against it).
  MotionEvidence evidence;
  const bool measure =
      (options.merge || options.split || (options.shift && options.motion_parts)) && T >= 2;
  if (measure) {
    evidence = measure_motion(model, footage, flow, options, progress.sub(0, 0.5));
    result.agreement = edge_agreement(model, evidence, options);
    result.length = length_variation(evidence, options);
  }
  ArticulatedModel current = model;
  std::vector<int> origin(model.skeleton.size());
  std::iota(origin.begin(), origin.end(), 0);
  auto take = [&](SkeletonEdit&& edit) {
    origin = compose(origin, edit.origin);
    for (std::string& line : edit.changes) result.changes.push_back(std::move(line));
    current = std::move(edit.model);
  };

  progress.report("skeleton_update", 0.5, "shifting, growing and refining the skeleton");
  if (options.shift) take(shift_bones(current, options, evidence.vertex_part));
  if (options.grow) take(grow_skeleton(current, &result.history, options));
  if (measure && options.merge) take(merge_bones(current, remap_evidence(evidence, origin), options));
  // Bones merged just now have no evidence of their own, so they are not split again.
  if (measure && options.split) {
    std::vector<uint8_t> skip(current.skeleton.size(), 0);
    if (options.split_once)
      for (int b = 0; b < current.skeleton.size(); ++b)
        skip[b] = result.history.jointed.count(current.skeleton.bones[b].name) > 0;
    SkeletonEdit edit = create_joints(current, remap_evidence(evidence, origin), options, skip);
    // The sections of the bones split just now are the bones without an origin.
    for (int b = 0; b < edit.model.skeleton.size(); ++b)
      if (edit.origin[b] < 0) result.history.jointed.insert(edit.model.skeleton.bones[b].name);
    take(std::move(edit));
  }
  if (options.joints) take(update_joints(current, options).edit);
  if (options.upsample) take(upsample_skeleton(current, options));
  progress.check();

  if (options.recompute_weights)
    current.weights = skinning_weights(current.vertices, current.gaussians, options.skinning);
  result.pose_change_carried = pose_change(posed_frames(current), target);
  result.pose_change = result.pose_change_carried;
  if (options.refit_motion && result.pose_change_carried.max > 1e-9) {
    current.poses = refit_motion(current, target, options, progress.sub(0.6, 0.95));
    result.pose_change = pose_change(posed_frames(current), target);
  }
  current.Check();

  result.structure_changed = !same_structure(model.skeleton, current.skeleton);
  const double extent = skeleton_extent(model.skeleton);
  if (!result.structure_changed) {
    double shift = 0;
    for (int b = 0; b < model.skeleton.size(); ++b)
      shift = std::max({shift, (model.skeleton.bones[b].head - current.skeleton.bones[b].head).norm(),
                        (model.skeleton.bones[b].tail - current.skeleton.bones[b].tail).norm()});
    result.max_joint_shift = extent > 0 ? shift / extent : 0;
  }
  result.changed = result.structure_changed || result.max_joint_shift > options.joint_tolerance;
  // Rounding is no change: a model already settled must read as unchanged.
  const double tiny = 1e-9;
  auto moved = [&](const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double scale) {
    return a.rows() != b.rows() || a.cols() != b.cols() ||
           (a.size() > 0 && (a - b).cwiseAbs().maxCoeff() > tiny * scale);
  };
  result.model_changed =
      result.structure_changed || result.max_joint_shift > tiny ||
      moved(model.gaussians.centers, current.gaussians.centers, extent) ||
      moved(model.gaussians.scales, current.gaussians.scales, model.gaussians.scales.maxCoeff()) ||
      moved(model.weights, current.weights, 1) || result.pose_change.max > tiny;
  result.bones_after = current.skeleton.size();

  if (options.debug_pictures && T > 0) {
    progress.report("skeleton_update", 0.95, "drawing the skeleton");
    std::vector<int> frames = options.debug_frames;
    if (frames.empty()) frames.push_back(current.canonical_frame);
    for (int f : frames) {
      if (f >= T) continue;
      const cv::Mat frame = footage.num_frames() == T ? footage.frames[f] : cv::Mat();
      char name[64];
      std::snprintf(name, sizeof name, "skeleton_%05d.png", f);
      result.pictures.push_back({name, draw_skeleton(frame, current, f)});
      std::snprintf(name, sizeof name, "skeleton_bones_%05d.png", f);
      result.pictures.push_back({name, draw_bone_regions(frame, current, f)});
    }
  }
  result.model = std::move(current);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  progress.report("skeleton_update", 1, "skeleton updated");
  return result;
}

std::function<SkeletonStep(ArticulatedModel&, int)> skeleton_update_hook(
    const Footage& footage, const Flow& flow, const SkeletonUpdateOptions& options,
    int upsample_epoch, std::shared_ptr<SkeletonUpdateResult> last, const Progress& progress) {
  options.Check();
  auto history = std::make_shared<SkeletonHistory>();
  return [&footage, &flow, options, upsample_epoch, last, progress, history](
             ArticulatedModel& model, int epoch) {
    SkeletonUpdateOptions o = options;
    if (upsample_epoch >= 0)
      o = epoch < upsample_epoch   ? options.adapt_stage()
          : epoch == upsample_epoch ? options.upsample_stage()
                                    : options.refine_stage();
    SkeletonUpdateResult r = skeleton_update(model, footage, flow, *history, o, progress);
    *history = r.history;
    model = std::move(r.model);
    const SkeletonStep step{r.model_changed, r.changed};
    if (last) {
      r.model = ArticulatedModel{};
      *last = std::move(r);
    }
    return step;
  };
}

}  // namespace s3o
