#include "s3o/coarse/coarse_fit.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "s3o/core/error.h"
#include "s3o/core/threads.h"
#include "s3o/fine/observations.h"
#include "s3o/fine/tracking.h"

namespace s3o {

EnergyOptions CoarseFitOptions::default_energy() {
  EnergyOptions e;
  // The coarse mesh already has the right detail; keep it and move it as a whole.
  e.laplacian = 2.0;
  e.laplacian_of_displacement = true;
  e.symmetry = 0.5;
  e.displacement = 0.02;
  e.part = 0.3;
  e.coverage_stride = 1;
  e.flow_stride = 2;
  e.rigidity_stride = 4;
  return e;
}

void CoarseFitOptions::Check() const {
  require(neighbours >= 0 && neighbours <= 50, "coarse_fit.neighbours must be between 0 and 50");
  require(neighbour_step >= 1 && neighbour_step <= 50, "coarse_fit.neighbour_step must be between 1 and 50");
  require(neighbour_weight >= 0 && neighbour_weight <= 10, "coarse_fit.neighbour_weight must be between 0 and 10");
  require(rounds >= 1 && rounds <= 100, "coarse_fit.rounds must be between 1 and 100");
  require(rigid_rounds >= 0 && rigid_rounds <= rounds, "coarse_fit.rigid_rounds must be between 0 and coarse_fit.rounds");
  require(iterations >= 1 && iterations <= 1000, "coarse_fit.iterations must be between 1 and 1000");
  require(root_rounds >= 0 && root_rounds <= 20, "coarse_fit.root_rounds must be between 0 and 20");
  require(threads >= 0, "coarse_fit.threads must be 0 (all cores) or more");
  require(part_labels.empty() || part_labels.type() == CV_32SC1,
          "coarse_fit.part_labels must be a CV_32SC1 label image");
  energy.Check();
}

ArticulatedModel coarse_model_from_shape(const CoarseShape& shape, const Footage& footage,
                                         const SkinningOptions& skinning) {
  if (shape.V.rows() == 0 || shape.F.rows() == 0) throw InputError("the coarse shape has no mesh");
  if (shape.lifted.skeleton.size() == 0) throw InputError("the coarse shape has no skeleton");
  const int T = footage.num_frames();
  if (T == 0) throw InputError("the footage has no frames");
  if (shape.canonical_frame < 0 || shape.canonical_frame >= T)
    throw InputError("the coarse shape's canonical frame is not in the footage");
  ArticulatedModel m;
  m.vertices = shape.V;
  m.faces = shape.F;
  m.skeleton = shape.lifted.skeleton;
  m.symmetric_bones = shape.lifted.symmetric_bones;
  m.gaussians = gaussian_bones_from_skeleton(m.skeleton, skinning);
  m.weights = skinning_weights(m.vertices, m.gaussians, skinning);
  const CameraGuess& g = shape.lifted.camera;
  const cv::Size size = footage.working_size;
  m.camera.fx = g.K(0, 0);
  m.camera.fy = g.K(1, 1);
  m.camera.cx = g.K(0, 2);
  m.camera.cy = g.K(1, 2);
  m.camera.width = size.width;
  m.camera.height = size.height;
  const double s = g.scale > 0 ? g.scale : 1.0;
  // A pinhole is blind to a uniform scale about its centre: s R x + t projects as R x + t / s.
  const FramePose pose = root_pose(g.R, g.t / s, m.skeleton.size());
  m.poses.assign(T, pose);
  m.canonical_frame = shape.canonical_frame;
  m.Check();
  return m;
}

void use_coarse_parts(const CoarseShape& shape, CoarseFitOptions* options) {
  options->part_labels = shape.canonical_parts;
  options->bone_part.resize(shape.lifted.skeleton.size());
  for (int b = 0; b < shape.lifted.skeleton.size(); ++b) options->bone_part[b] = b + 1;
}

ArticulatedModel fit_coarse_model(const ArticulatedModel& initial, const Footage& footage, const Flow& flow,
                                  const CoarseFitOptions& options, const Progress& progress) {
  options.Check();
  initial.Check();
  const int T = footage.num_frames();
  if (initial.num_frames() != T)
    throw InputError("the coarse model has " + std::to_string(initial.num_frames()) + " poses for " +
                     std::to_string(T) + " frames");
  ProgressClock clock(progress, "coarse");
  clock.tick(0.0, "coarse fit: preparing the silhouettes", true);
  const Observations obs = make_observations(footage, options.use_flow ? flow : Flow{});
  const int c = initial.canonical_frame;
  if (!obs.frames[c].usable)
    throw InputError("the mask of the canonical frame " + std::to_string(c) + " is empty or too small to fit to");
  FitState state = make_fit_state(initial, options.energy.rigidity_lambda);
  const int threads = resolve_threads(options.threads);
  auto device = std::make_shared<const RayDevice>();

  // The window: the canonical frame and its usable neighbours, which start at its pose.
  std::vector<int> frames = {c};
  for (int k = 1; k <= options.neighbours; ++k)
    for (int t : {c - k * options.neighbour_step, c + k * options.neighbour_step})
      if (t >= 0 && t < T && obs.frames[t].usable) frames.push_back(t);
  std::sort(frames.begin(), frames.end());
  for (int t : frames) state.poses[t] = state.poses[c];
  std::vector<FrameMotion> motion(T, FrameMotion::kFixed);
  for (int t : frames)
    motion[t] = t != c ? FrameMotion::kFull : options.hold_canonical_view ? FrameMotion::kFixed : FrameMotion::kRoot;
  std::vector<double> weight(T, options.neighbour_weight);
  weight[c] = 1.0;

  PartObservation parts;
  const bool use_parts = !options.part_labels.empty() && !options.bone_part.empty();
  if (use_parts) {
    if (options.part_labels.size() != obs.size)
      throw InputError("coarse_fit.part_labels must have the working resolution");
    if (static_cast<int>(options.bone_part.size()) != state.skeleton.size())
      throw InputError("coarse_fit.bone_part must give one part id per bone");
    parts = make_part_observation(options.part_labels, options.bone_part, c);
  }

  const double fit_end = options.root_rounds > 0 && static_cast<int>(frames.size()) < T ? 0.8 : 0.98;
  for (int round = 0; round < options.rounds; ++round) {
    SolveRequest request;
    request.frames = frames;
    request.motion = motion;
    request.frame_weight = weight;
    request.move_focal = true;
    request.move_shape = round >= options.rigid_rounds;
    request.parts = use_parts ? &parts : nullptr;
    request.offset = round;
    request.max_iterations = options.iterations;
    request.threads = threads;
    const double b = fit_end * round / options.rounds, e = fit_end * (round + 1) / options.rounds;
    solve_energy(state, obs, options.energy, request, &clock, b, e, device);
    if (request.move_shape && options.hold_shape_depth) state.vertices.col(2) = initial.vertices.col(2);
    clock.tick(e, "coarse fit: round " + std::to_string(round + 1) + " of " + std::to_string(options.rounds));
  }
  // Skin weights of the fitted shape from the Gaussian bones carried with the vertices
  // they skin: the fit moves thin limbs off their bones (creature-s2: the lower front legs
  // by twice their radius), and the bones' own Gaussians would give them to the body.
  state.gaussians = carry_gaussian_bones(state.gaussians, initial.vertices, Eigen::MatrixXd(state.vertices),
                                         initial.weights);
  state.weights = skinning_weights(Eigen::MatrixXd(state.vertices), state.gaussians);
  state.refresh(options.energy.rigidity_lambda);

  // Root poses of the other frames, propagated outwards from the window.
  if (options.root_rounds > 0 && static_cast<int>(frames.size()) < T) {
    TrackingOptions tracking;
    tracking.rounds = options.root_rounds;
    tracking.iterations = options.iterations;
    tracking.bones = false;
    tracking.hypotheses = false;
    // No pose retrieval either: with the root alone and the coarse shape, no retrieved pose
    // beat a tracked one on any bench clip, and trying them cost up to 11 s of the phase.
    tracking.retrieval.candidates = 0;
    tracking.flow = options.use_flow;
    tracking.energy = options.energy;
    tracking.threads = threads;
    // Frames inside [front, back] that are not in the window (unusable) are tracked too:
    // they copy their neighbour.
    track_frames(state, obs, frames.front(), frames.back(), tracking, &clock, fit_end, 0.98, device);
  } else {
    for (int t = 0; t < T; ++t)
      if (motion[t] == FrameMotion::kFixed) {
        int best = frames.front();
        for (int f : frames)
          if (std::abs(f - t) < std::abs(best - t)) best = f;
        state.poses[t] = state.poses[best];
      }
  }
  ArticulatedModel out = initial;
  store_fit_state(state, &out);
  out.Check();
  clock.tick(1.0, "coarse fit done", true);
  return out;
}

}  // namespace s3o
