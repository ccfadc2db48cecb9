#include "s3o/fine/energy_solve.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <string>

#include <ceres/autodiff_cost_function.h>
#include <ceres/ceres.h>
#include <opencv2/core/utility.hpp>

#include "s3o/core/error.h"
#include "s3o/energies/dynamic_rigidity.h"
#include "s3o/energies/mesh_graph.h"
#include "s3o/energies/motion_smoothness.h"
#include "s3o/energies/optical_flow.h"
#include "s3o/energies/pose_cache.h"
#include "s3o/energies/silhouette_coverage.h"
#include "s3o/energies/silhouette_outside.h"
#include "s3o/energies/subsample.h"
#include "s3o/energies/texture.h"
#include "s3o/fine/vertex_colours.h"
#include "s3o/render/silhouette.h"

namespace s3o {

// ---------------------------------------------------------------------------------------
// FitState

PinholeCamera FitState::current_camera() const {
  PinholeCamera c = camera;
  const double aspect = camera.fx > 0 ? camera.fy / camera.fx : 1.0;
  c.fx = focal;
  c.fy = focal * aspect;
  return c;
}

Eigen::MatrixXd FitState::posed(int t) const {
  return pose_vertices(vertices, weights, bone_transforms(skeleton, poses.at(t)));
}

double FitState::pixels_per_unit() const {
  if (poses.empty()) return 1.0;
  const int c = std::clamp(canonical_frame, 0, num_frames() - 1);
  const double z = poses[c].translation.z();
  const double ppu = z > 1e-9 ? focal / z : 1.0;
  return std::isfinite(ppu) && ppu > 1e-9 ? ppu : 1.0;
}

void FitState::refresh(double rigidity_lambda) {
  const int N = num_vertices();
  if (weights.rows() != N || weights.cols() != skeleton.size())
    throw Error("the skin weights do not match the mesh and the skeleton");
  posings = vertex_posings(skeleton, sparse_skin(weights));
  edges = mesh_edges(faces);
  rigidity = rigidity_coefficients(weights, edges, rigidity_lambda);
  neighbors = vertex_neighbors(faces, N);
  dominant = dominant_bones(weights);
  symmetry_maps = bone_symmetry_maps(skeleton, symmetric_bones, &partner);
  if (reference.rows() != N) reference = vertices;
  reference_laplacian.setZero(N, 3);
  for (int i = 0; i < N; ++i) {
    if (neighbors[i].empty()) continue;
    Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
    for (int j : neighbors[i]) mean += reference.row(j);
    reference_laplacian.row(i) = reference.row(i) - mean / static_cast<double>(neighbors[i].size());
  }
}

FitState make_fit_state(const ArticulatedModel& model, double rigidity_lambda) {
  model.Check();
  FitState s;
  s.vertices = model.vertices;
  s.reference = s.vertices;
  s.faces = model.faces;
  s.skeleton = model.skeleton;
  s.symmetric_bones = model.symmetric_bones;
  s.gaussians = model.gaussians;
  s.weights = model.weights;
  s.poses = model.poses;
  s.focal = model.camera.fx;
  s.focal_prior = model.camera.fx;
  s.camera = model.camera;
  s.canonical_frame = model.canonical_frame;
  s.refresh(rigidity_lambda);
  return s;
}

void store_fit_state(const FitState& s, ArticulatedModel* model) {
  model->vertices = s.vertices;
  model->faces = s.faces;
  model->skeleton = s.skeleton;
  model->symmetric_bones = s.symmetric_bones;
  model->gaussians = s.gaussians;
  model->weights = s.weights;
  model->poses = s.poses;
  model->camera = s.current_camera();
  model->canonical_frame = s.canonical_frame;
}

// ---------------------------------------------------------------------------------------
// Rendering

FrameRender render_frame(const FitState& state, int t, bool visibility,
                         const std::shared_ptr<const RayDevice>& device) {
  FrameRender r;
  const PinholeCamera camera = state.current_camera();
  r.posed = state.posed(t);
  r.uv = project_vertices(camera, r.posed, &r.in_front);
  if (!r.posed.allFinite()) {  // a broken pose renders nothing rather than throwing
    r.silhouette = cv::Mat::zeros(camera.height, camera.width, CV_8UC1);
    r.in_front.assign(r.in_front.size(), 0);
    if (visibility) r.visible.assign(r.in_front.size(), 0);
    return r;
  }
  render_silhouette(r.posed, state.faces, camera, &r.silhouette);
  r.outline = outline_vertices(r.posed, state.faces, camera, r.silhouette);
  if (visibility) {
    const RayScene scene(r.posed, state.faces, device);
    r.visible = vertex_visibility(scene, camera);
  }
  return r;
}

double silhouette_iou(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty() || a.size() != b.size()) return 0.0;
  const cv::Mat A = a != 0, B = b != 0;
  const double inter = cv::countNonZero(A & B), uni = cv::countNonZero(A | B);
  return uni > 0 ? inter / uni : 1.0;
}

PartObservation make_part_observation(const cv::Mat& labels, const std::vector<int>& bone_part,
                                      int frame, int min_pixels) {
  if (labels.empty() || labels.type() != CV_32SC1)
    throw InputError("part labels must be a CV_32SC1 image");
  PartObservation p;
  p.frame = frame;
  p.fields.resize(bone_part.size());
  std::map<int, std::shared_ptr<const DistanceField>> by_label;
  for (size_t b = 0; b < bone_part.size(); ++b) {
    const int id = bone_part[b];
    if (id <= 0) continue;
    auto it = by_label.find(id);
    if (it == by_label.end()) {
      const cv::Mat region = labels == id;
      std::shared_ptr<const DistanceField> field;
      if (cv::countNonZero(region) >= std::max(1, min_pixels))
        field = std::make_shared<const DistanceField>(region);
      it = by_label.emplace(id, field).first;
    }
    p.fields[b] = it->second;
  }
  return p;
}

// ---------------------------------------------------------------------------------------
// Options

void EnergyOptions::Check() const {
  auto nonneg = [](double v, const char* name) {
    require(v >= 0 && std::isfinite(v), std::string("energy weight ") + name + " must be non-negative");
  };
  nonneg(outside, "outside");
  nonneg(outside_faces, "outside_faces");
  nonneg(outside_face_margin, "outside_face_margin");
  nonneg(coverage, "coverage");
  nonneg(coverage_tangent, "coverage_tangent");
  nonneg(flow, "flow");
  nonneg(texture, "texture");
  nonneg(part, "part");
  nonneg(rigidity, "rigidity");
  nonneg(laplacian, "laplacian");
  nonneg(symmetry, "symmetry");
  nonneg(displacement, "displacement");
  nonneg(smooth_translation, "smooth_translation");
  nonneg(smooth_rotation, "smooth_rotation");
  nonneg(bone_velocity, "bone_velocity");
  nonneg(rest_prior, "rest_prior");
  nonneg(limb_plane, "limb_plane");
  nonneg(midline_plane, "midline_plane");
  nonneg(focal_prior, "focal_prior");
  require(rigidity_lambda > 0 && std::isfinite(rigidity_lambda), "rigidity_lambda must be positive");
  require(symmetry_max_distance > 0 && symmetry_max_distance <= 1,
          "symmetry_max_distance must be in (0, 1]");
  silhouette_loss.Check();
  flow_loss.Check();
  rigidity_loss.Check();
  texture_loss.Check();
  check_stride(outside_stride, "outside_stride");
  check_stride(outside_face_stride, "outside_face_stride");
  check_stride(coverage_stride, "coverage_stride");
  check_stride(flow_stride, "flow_stride");
  check_stride(rigidity_stride, "rigidity_stride");
  check_stride(part_stride, "part_stride");
  check_stride(texture_stride, "texture_stride");
  check_stride(shape_stride, "shape_stride");
}

// ---------------------------------------------------------------------------------------
// Small costs of this file

namespace {

struct FocalPriorCost {
  double center = 1, weight = 1;
  template <typename T>
  bool operator()(const T* f, T* r) const {
    r[0] = T(weight / center) * (f[0] - T(center));  // center > 0
    return true;
  }
};

// r = weight * (x - target), 3 residuals on one vertex.
class DisplacementCost final : public ceres::SizedCostFunction<3, 3> {
 public:
  DisplacementCost(const double* target, double weight)
      : target_{target[0], target[1], target[2]}, weight_(weight) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    for (int c = 0; c < 3; ++c) r[c] = weight_ * (p[0][c] - target_[c]);
    if (J && J[0])
      for (int i = 0; i < 9; ++i) J[0][i] = (i % 4 == 0) ? weight_ : 0.0;
    return true;
  }

 private:
  double target_[3];
  double weight_;
};

// r = weight * (x_i - mean_j x_j - target): the paper's L_shape with target 0, or the
// Laplacian of the displacement from a reference with target L(reference).
class LaplacianTargetCost final : public ceres::CostFunction {
 public:
  LaplacianTargetCost(int num_neighbors, const double* target, double weight)
      : num_neighbors_(num_neighbors), target_{target[0], target[1], target[2]}, weight_(weight) {
    set_num_residuals(3);
    for (int k = 0; k <= num_neighbors; ++k) mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    const double inv = 1.0 / std::max(1, num_neighbors_);
    for (int c = 0; c < 3; ++c) {
      double mean = 0;
      for (int k = 1; k <= num_neighbors_; ++k) mean += p[k][c];
      r[c] = weight_ * (p[0][c] - inv * mean - target_[c]);
    }
    if (J)
      for (int k = 0; k <= num_neighbors_; ++k) {
        if (!J[k]) continue;
        const double d = k == 0 ? weight_ : -weight_ * inv;
        for (int i = 0; i < 9; ++i) J[k][i] = (i % 4 == 0) ? d : 0.0;
      }
    return true;
  }

 private:
  int num_neighbors_;
  double target_[3];
  double weight_;
};

bool all_in_front(const FrameRender& r, int n) { return n >= 0 && n < static_cast<int>(r.in_front.size()) && r.in_front[n]; }

// Whether uv lies on a mask pixel.
bool inside_mask(const cv::Mat& mask, double u, double v) {
  const double fu = std::floor(u), fv = std::floor(v);
  if (!(fu >= 0 && fv >= 0 && fu < mask.cols && fv < mask.rows)) return false;
  return mask.at<uint8_t>(static_cast<int>(fv), static_cast<int>(fu)) != 0;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// The solve

SolveReport solve_energy(FitState& state, const Observations& obs, const EnergyOptions& options,
                         const SolveRequest& request, ProgressClock* clock, double begin, double end,
                         const std::shared_ptr<const RayDevice>& device) {
  options.Check();
  const int T = state.num_frames();
  const int N = state.num_vertices();
  const int B = state.skeleton.size();
  if (obs.num_frames() != T)
    throw InputError("the observations have " + std::to_string(obs.num_frames()) +
                     " frames, the model " + std::to_string(T));
  if (!request.motion.empty() && static_cast<int>(request.motion.size()) != T)
    throw InputError("the solve request must give the motion of every frame");
  if (static_cast<int>(state.posings.size()) != N) throw Error("the fit state was not refreshed");
  std::vector<int> frames = request.frames;
  std::sort(frames.begin(), frames.end());
  frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
  for (int t : frames)
    if (t < 0 || t >= T) throw InputError("frame " + std::to_string(t) + " is not in the clip");
  SolveReport report;
  if (frames.empty() || N == 0) return report;
  auto motion = [&](int t) { return request.motion.empty() ? FrameMotion::kFull : request.motion[t]; };
  if (!request.frame_weight.empty() && static_cast<int>(request.frame_weight.size()) != T)
    throw InputError("the solve request must give the weight of every frame");
  for (double w : request.frame_weight)
    if (!(w >= 0) || !std::isfinite(w)) throw InputError("frame weights must be non-negative");
  auto frame_weight = [&](int t) { return request.frame_weight.empty() ? 1.0 : request.frame_weight[t]; };

  const int K = static_cast<int>(frames.size());
  std::vector<int> slot(T, -1);
  for (int k = 0; k < K; ++k) slot[frames[k]] = k;
  const PinholeCamera camera = state.current_camera();
  const FocalProjection projection = FocalProjection::from_camera(camera);
  const double ppu = state.pixels_per_unit();

  // Render every requested frame (independent, so spread over OpenCV's threads).
  const bool want_flow = request.flow && options.flow > 0 && !obs.pairs.empty();
  const bool want_parts = request.parts && options.part > 0 && request.parts->frame >= 0 &&
                          request.parts->frame < T && slot[request.parts->frame] >= 0;
  const bool want_texture = options.texture > 0 && state.colours.rows() == N &&
                            static_cast<int>(state.coloured.size()) == N;
  auto has_texture = [&](int t) { return want_texture && obs.frames[t].texture && obs.frames[t].usable; };
  std::vector<uint8_t> need_visibility(K, 0);
  for (int k = 0; k < K; ++k) {
    const int t = frames[k];
    if (has_texture(t)) need_visibility[k] = 1;
    if (want_flow && ((obs.has_flow(t) && t + 1 < T && slot[t + 1] >= 0) ||
                      (t > 0 && obs.has_flow(t - 1) && slot[t - 1] >= 0)))
      need_visibility[k] = 1;
    if (want_parts && t == request.parts->frame) need_visibility[k] = 1;
  }
  auto clock0 = std::chrono::steady_clock::now();
  auto lap = [&]() {
    const auto now = std::chrono::steady_clock::now();
    const double d = std::chrono::duration<double>(now - clock0).count();
    clock0 = now;
    return d;
  };
  std::vector<FrameRender> renders(K);
  cv::parallel_for_(cv::Range(0, K), [&](const cv::Range& range) {
    for (int k = range.start; k < range.end; ++k)
      renders[k] = render_frame(state, frames[k], need_visibility[k] != 0, device);
  });
  if (clock) clock->tick(begin, "finding correspondences");
  report.render_seconds = lap();

  // The pose cache over the requested frames; it must outlive the problem.
  std::vector<FramePose*> cached;
  for (int t : frames) cached.push_back(&state.poses[t]);
  auto cache = std::make_shared<PoseCache>(state.skeleton, cached);
  double* focal = &state.focal;
  double* V = state.vertices.data();

  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = cache.get();
  ceres::Problem problem(problem_options);
  ceres::LossFunction* silhouette_loss = make_loss(options.silhouette_loss);
  ceres::LossFunction* flow_loss = make_loss(options.flow_loss);
  ceres::LossFunction* rigidity_loss = make_loss(options.rigidity_loss);
  ceres::LossFunction* texture_loss = make_loss(options.texture_loss);
  bool silhouette_loss_used = false, flow_loss_used = false, rigidity_loss_used = false;
  bool texture_loss_used = false;

  auto point = [&](int t, int n) { return CachedPoint{slot[t], &state.posings[n], V + 3 * n}; };
  auto moves = [&](int t) { return motion(t) != FrameMotion::kFixed; };
  auto bones_move = [&](int t) { return motion(t) == FrameMotion::kFull; };
  const int offset = request.offset;

  for (int k = 0; k < K; ++k) {
    const int t = frames[k];
    const FrameObservation& o = obs.frames[t];
    const FrameRender& r = renders[k];
    const bool relevant = moves(t) || request.move_shape || request.move_focal;
    const double fw = frame_weight(t);
    if (!relevant || fw <= 0) continue;
    // Silhouettes.
    if (o.usable && o.field) {
      if (options.outside > 0) {
        const std::vector<int> verts =
            silhouette_outside_vertices(r.outline, r.in_front, {options.outside, options.outside_stride, offset + t});
        for (int n : verts) {
          make_cached_residual(SilhouetteOutsideTerm{o.field, projection, fw * options.outside}, cache, {point(t, n)}, focal)
              .add_to(&problem, silhouette_loss);
          silhouette_loss_used = true;
        }
      }
      if (options.outside_faces > 0 && !r.outline.empty()) {
        SilhouetteOutsideFaceOptions fo;
        fo.margin = options.outside_face_margin;
        fo.stride = options.outside_face_stride;
        fo.offset = offset + t;
        for (int f : silhouette_outside_faces(state.faces, r.uv, r.in_front, *o.field, fo)) {
          make_cached_residual(SilhouetteOutsideFaceTerm{o.field, projection, fw * options.outside_faces}, cache,
                               {point(t, state.faces(f, 0)), point(t, state.faces(f, 1)), point(t, state.faces(f, 2))},
                               focal)
              .add_to(&problem, silhouette_loss);
          silhouette_loss_used = true;
        }
      }
      if (options.coverage > 0 && !r.outline.empty()) {
        CoverageOptions co;
        co.stride = options.coverage_stride;
        co.offset = offset + t;
        for (const CoverageMatch& m : coverage_correspondences(*o.field, o.mask, r.silhouette, r.uv, r.outline, co)) {
          if (!all_in_front(r, m.vertex)) continue;
          make_cached_residual(SilhouetteCoverageTerm{m.target, m.normal, projection, fw * options.coverage,
                                                      options.coverage_tangent},
                               cache, {point(t, m.vertex)}, focal)
              .add_to(&problem, silhouette_loss);
          silhouette_loss_used = true;
        }
      }
    }
    // Texture: only well inside the mask, where the colour is the subject's.
    if (has_texture(t) && !r.visible.empty()) {
      int count = 0;
      for (int n : texture_vertices(state, r, o, true)) {
        if (!keep_kth(count++, options.texture_stride, offset + t)) continue;
        TextureTerm term;
        term.image = o.texture;
        term.projection = projection;
        for (int c = 0; c < 3; ++c) term.colour[c] = state.colours(n, c);
        term.weight = fw * options.texture;
        make_cached_residual(term, cache, {point(t, n)}, focal).add_to(&problem, texture_loss);
        texture_loss_used = true;
      }
    }
    // Part silhouettes.
    if (want_parts && t == request.parts->frame && !r.visible.empty()) {
      int count = 0;
      for (int n = 0; n < N; ++n) {
        if (!r.visible[n] || !r.in_front[n]) continue;
        const int b = state.dominant[n];
        if (b < 0 || b >= static_cast<int>(request.parts->fields.size()) || !request.parts->fields[b]) continue;
        if (!keep_kth(count++, options.part_stride, offset)) continue;
        make_cached_residual(SilhouetteOutsideTerm{request.parts->fields[b], projection, fw * options.part}, cache,
                             {point(t, n)}, focal)
            .add_to(&problem, silhouette_loss);
        silhouette_loss_used = true;
      }
    }
  }

  // Pairs of consecutive requested frames: flow and rigidity.
  for (int k = 0; k + 1 < K; ++k) {
    const int t = frames[k];
    if (frames[k + 1] != t + 1) continue;
    const bool relevant = moves(t) || moves(t + 1) || request.move_shape || request.move_focal;
    if (!relevant) continue;
    const FrameRender& r0 = renders[k];
    const FrameRender& r1 = renders[k + 1];
    const double pw = std::min(frame_weight(t), frame_weight(t + 1));
    if (want_flow && obs.has_flow(t) && pw > 0) {
      const PairObservation& p = obs.pairs[t];
      // Forward: visible in t, moves with forward[t]; backward: visible in t + 1.
      for (int dir = 0; dir < 2; ++dir) {
        const FrameRender& from = dir == 0 ? r0 : r1;
        const FrameRender& to = dir == 0 ? r1 : r0;
        const int tf = dir == 0 ? t : t + 1, tt = dir == 0 ? t + 1 : t;
        if (from.visible.empty()) continue;
        const cv::Mat& valid = dir == 0 ? p.forward_valid : p.backward_valid;
        const cv::Mat& mask = obs.frames[tf].mask;
        FlowSelectionOptions fo;
        fo.stride = options.flow_stride;
        fo.offset = offset + t + dir;
        for (int n : flow_vertices(from.visible, from.uv, valid, fo)) {
          if (!all_in_front(from, n) || !all_in_front(to, n)) continue;
          if (options.flow_inside_mask_only && !mask.empty() && !inside_mask(mask, from.uv(n, 0), from.uv(n, 1)))
            continue;
          make_cached_residual(OpticalFlowTerm{dir == 0 ? p.forward : p.backward, projection, pw * options.flow}, cache,
                               {point(tf, n), point(tt, n)}, focal)
              .add_to(&problem, flow_loss);
          flow_loss_used = true;
        }
      }
    }
    if (request.rigidity && options.rigidity > 0 && (bones_move(t) || bones_move(t + 1) || request.move_shape)) {
      for (int e : rigidity_edges(state.edges, {options.rigidity_stride, offset + t})) {
        const int i = state.edges(e, 0), j = state.edges(e, 1);
        DynamicRigidityTerm term;
        term.coefficient = state.rigidity[e];
        term.weight = options.rigidity * ppu;
        make_cached_residual(term, cache, {point(t, i), point(t, j), point(t + 1, i), point(t + 1, j)}, focal)
            .add_to(&problem, rigidity_loss);
        rigidity_loss_used = true;
      }
    }
  }

  // The bones the plane priors hold: the limb-plane prior both bones of every mirrored
  // pair, the midline-plane prior the others but the root (the bones without a mirror).
  std::vector<int> limb_bones, midline_bones;
  std::vector<uint8_t> paired(B, 0);
  for (const auto& pair : state.symmetric_bones)
    for (int bone : pair)
      if (bone > 0 && bone < B) {
        paired[bone] = 1;
        if (options.limb_plane > 0) limb_bones.push_back(bone);
      }
  if (options.midline_plane > 0)
    for (int bone = 1; bone < B; ++bone)
      if (!paired[bone]) midline_bones.push_back(bone);

  // Temporal smoothness of the motion, and the priors on the bones' rotations.
  if (request.smoothness) {
    for (int k = 0; k < K; ++k) {
      const int t = frames[k];
      const bool has_next = k + 1 < K && frames[k + 1] == t + 1;
      const bool has_triple = has_next && k + 2 < K && frames[k + 2] == t + 2;
      if (has_triple && (moves(t) || moves(t + 1) || moves(t + 2))) {
        FramePose &a = state.poses[t], &b = state.poses[t + 1], &c = state.poses[t + 2];
        if (options.smooth_translation > 0)
          make_motion_smoothness_residual(MotionBlock::kTranslation, a.translation_block(), b.translation_block(),
                                          c.translation_block(), options.smooth_translation * ppu)
              .add_to(&problem);
        if (options.smooth_rotation > 0)
          for (int bone = 0; bone < B; ++bone)
            make_motion_smoothness_residual(MotionBlock::kRotation, a.rotation_block(bone), b.rotation_block(bone),
                                            c.rotation_block(bone), options.smooth_rotation)
                .add_to(&problem);
      }
      if (options.rest_prior > 0 && bones_move(t))
        for (int bone = 1; bone < B; ++bone)
          make_rotation_rest_residual(state.poses[t].rotation_block(bone), options.rest_prior).add_to(&problem);
      if (bones_move(t))
        for (int bone : limb_bones)
          make_rotation_plane_residual(state.poses[t].rotation_block(bone), options.limb_plane).add_to(&problem);
      if (bones_move(t))
        for (int bone : midline_bones)
          make_rotation_plane_residual(state.poses[t].rotation_block(bone), options.midline_plane).add_to(&problem);
      if (has_next && options.bone_velocity > 0 && (bones_move(t) || bones_move(t + 1)))
        for (int bone = 1; bone < B; ++bone)
          make_motion_smoothness_residual(MotionBlock::kRotation, state.poses[t].rotation_block(bone),
                                          state.poses[t + 1].rotation_block(bone), nullptr, options.bone_velocity)
              .add_to(&problem);
    }
  }

  // The shape's regularisers.
  if (request.move_shape) {
    if (options.laplacian > 0)
      for (int i = 0; i < N; ++i) {
        if (state.neighbors[i].empty() || !keep_kth(i, options.shape_stride, offset)) continue;
        static const double kZero[3] = {0, 0, 0};
        const double* target = options.laplacian_of_displacement ? state.reference_laplacian.data() + 3 * i : kZero;
        std::vector<double*> blocks = {V + 3 * i};
        for (int j : state.neighbors[i]) blocks.push_back(V + 3 * j);
        problem.AddResidualBlock(new LaplacianTargetCost(static_cast<int>(state.neighbors[i].size()), target,
                                                         options.laplacian * ppu),
                                 nullptr, blocks);
      }
    if (options.symmetry > 0) {
      for (const ShapeSymmetryMatch& m :
           shape_symmetry_correspondences(Eigen::MatrixXd(state.vertices), state.faces, state.dominant, state.symmetry_maps,
                                          state.partner, options.symmetry_max_distance, options.shape_stride, offset))
        make_shape_symmetry_residual(m, state.symmetry_maps[m.bone], V, options.symmetry * ppu).add_to(&problem);
    }
    if (options.displacement > 0)
      for (int i = 0; i < N; ++i) {
        if (!keep_kth(i, options.shape_stride, offset)) continue;
        problem.AddResidualBlock(new DisplacementCost(state.reference.data() + 3 * i, options.displacement * ppu),
                                 nullptr, V + 3 * i);
      }
  }
  if (request.move_focal && options.focal_prior > 0 && state.focal_prior > 0)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<FocalPriorCost, 1, 1>(
                                 new FocalPriorCost{state.focal_prior, options.focal_prior}),
                             nullptr, focal);

  // The loss functions the problem does not own (unused ones).
  if (!silhouette_loss_used) delete silhouette_loss;
  if (!flow_loss_used) delete flow_loss;
  if (!rigidity_loss_used) delete rigidity_loss;
  if (!texture_loss_used) delete texture_loss;

  report.residual_blocks = problem.NumResidualBlocks();
  report.build_seconds = lap();
  if (report.residual_blocks == 0) return report;

  // What moves.
  int free_parameters = 0;
  if (problem.HasParameterBlock(focal)) {
    if (!request.move_focal) {
      problem.SetParameterBlockConstant(focal);
    } else {
      // No bounds: Ceres would project every step by a line search, doubling the
      // Jacobian evaluations; the prior keeps the focal length near its start.
      ++free_parameters;
    }
  }
  for (int t : frames) {
    FramePose& pose = state.poses[t];
    const FrameMotion m = motion(t);
    auto hold = [&](double* block, bool free) {
      if (!problem.HasParameterBlock(block)) return;
      if (free)
        free_parameters += 3;
      else
        problem.SetParameterBlockConstant(block);
    };
    hold(pose.translation_block(), m != FrameMotion::kFixed);
    hold(pose.rotation_block(0), m != FrameMotion::kFixed);
    for (int b = 1; b < B; ++b) hold(pose.rotation_block(b), m == FrameMotion::kFull);
  }
  for (int n = 0; n < N; ++n) {
    double* block = V + 3 * n;
    if (!problem.HasParameterBlock(block)) continue;
    if (request.move_shape)
      free_parameters += 3;
    else
      problem.SetParameterBlockConstant(block);
  }
  if (free_parameters == 0) return report;

  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = free_parameters <= 400 ? ceres::DENSE_NORMAL_CHOLESKY : ceres::SPARSE_NORMAL_CHOLESKY;
  so.max_num_iterations = std::max(1, request.max_iterations);
  so.num_threads = std::max(1, request.threads);
  so.function_tolerance = 1e-5;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  const double focal_before = state.focal;
  const ceres::Solver::Summary summary =
      solve_monitored(so, &problem, clock, begin, end, "solving " + std::to_string(K) + " frames");
  report.initial_cost = summary.initial_cost;
  report.final_cost = summary.final_cost;
  report.iterations = static_cast<int>(summary.iterations.size());
  report.solved = summary.termination_type != ceres::FAILURE;
  report.solve_seconds = lap();
  // Without bounds a wild step could make the focal length absurd; the prior makes that
  // all but impossible, and this keeps it impossible.
  if (!(state.focal > 0.05 * std::max(focal_before, state.focal_prior)) || !std::isfinite(state.focal))
    state.focal = focal_before;
  // Ceres only writes back accepted values, but a guard costs nothing: a NaN never leaves.
  if (!state.vertices.allFinite()) throw Error("the shape solve produced non-finite vertices");
  for (int t : frames)
    if (!state.poses[t].translation.allFinite() || !state.poses[t].rotations.allFinite())
      throw Error("the motion solve produced a non-finite pose");
  return report;
}

}  // namespace s3o
