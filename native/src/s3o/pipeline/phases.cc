#include "s3o/pipeline/phases.h"

#include <chrono>
#include <cmath>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/core/threads.h"
#include "s3o/pipeline/pictures.h"
#include "s3o/render/silhouette.h"
#include "s3o/source_hash.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace s3o {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The cache entry of a phase result: keyed by the preprocessed inputs, the settings and
// the build of the library (S3O_SOURCE_HASH), so changed code never reuses old results.
std::string stage_entry(const Preprocessed& pre, const std::string& phase, const json& settings,
                        const std::string& cache_dir) {
  const std::string key = hash_string(fs::path(pre.cache_entry).filename().string() + "|" + phase +
                                      "|" + settings.dump() + "|" + S3O_SOURCE_HASH);
  return resolve_cache_dir(cache_dir) + "/" + phase + "-" + key;
}

// Mask area and centroid (working pixels, corner convention); area 0 for an empty mask.
void area_centroid(const cv::Mat& mask, double* area, Eigen::Vector2d* centroid) {
  const cv::Moments m = cv::moments(mask, true);
  *area = m.m00;
  *centroid = m.m00 > 0 ? Eigen::Vector2d(m.m10 / m.m00 + 0.5, m.m01 / m.m00 + 0.5)
                        : Eigen::Vector2d::Zero();
}

// The coarse model from the coarse shape: Gaussian-bone skin weights, the camera guess
// as one clip camera, the canonical frame's root pose, every other frame aligned to its
// own mask.
ArticulatedModel model_from_shape(const CoarseShape& shape, const Footage& footage,
                                  const SkinningOptions& skinning) {
  ArticulatedModel m;
  m.vertices = shape.V;
  m.faces = shape.F;
  m.skeleton = shape.lifted.skeleton;
  m.symmetric_bones = shape.lifted.symmetric_bones;
  m.gaussians = gaussian_bones_from_skeleton(m.skeleton, skinning);
  m.weights = skinning_weights(m.vertices, m.gaussians, skinning);
  const CameraGuess& guess = shape.lifted.camera;
  m.camera.fx = guess.K(0, 0);
  m.camera.fy = guess.K(1, 1);
  m.camera.cx = guess.K(0, 2);
  m.camera.cy = guess.K(1, 2);
  m.camera.width = footage.working_size.width;
  m.camera.height = footage.working_size.height;
  m.canonical_frame = shape.canonical_frame;
  // A pinhole cannot tell s R x + t from R x + t / s (kinematics.h root_pose).
  const double s = guess.scale > 0 ? guess.scale : 1.0;
  const FramePose canonical = root_pose(guess.R, guess.t / s, m.skeleton.size());
  m.poses.assign(footage.num_frames(), canonical);
  return m;
}

}  // namespace

void PhaseOptions::Check() const {
  preprocess.Check();
  coarse.Check();
  skinning.Check();
  require(!out.empty(), "no output folder was given (--out)");
}

json phase_settings(const PhaseOptions& o) {
  const PreprocessOptions& p = o.preprocess;
  return {{"working_size", p.footage.working_size},
          {"fps", p.footage.fps ? json(*p.footage.fps) : json(nullptr)},
          {"flow", p.flow.method},
          {"dis_preset", p.flow.dis_preset},
          {"canonical_frame", o.coarse.canonical.frame},
          {"mesh_vertices", o.coarse.mesh.target_vertices},
          {"symmetry", o.coarse.lift.symmetry},
          {"threads", p.threads},
          {"version", S3O_VERSION}};
}

FramePose align_root_to_mask(const ArticulatedModel& model, const FramePose& pose,
                             const cv::Mat& mask) {
  double mask_area;
  Eigen::Vector2d mask_centre;
  area_centroid(mask, &mask_area, &mask_centre);
  if (mask_area <= 0) return pose;
  ArticulatedModel m = model;
  m.poses = {pose};
  FramePose& p = m.poses[0];
  cv::Mat sil;
  // Depth first (the apparent area goes as 1 / z^2), then the image-plane shift at the
  // new depth; twice, since each changes the other a little.
  for (int round = 0; round < 2; ++round) {
    const Eigen::MatrixXd V = posed_vertices(m, 0);
    render_silhouette(V, m.faces, m.camera, &sil);
    double area;
    Eigen::Vector2d centre;
    area_centroid(sil, &area, &centre);
    if (area <= 0) return pose;  // the model is out of view: keep what we had
    const double z = V.col(2).mean();
    if (!(z > 0)) return pose;
    const double z_new = z * std::sqrt(area / mask_area);
    // Moving along the ray through the centroid keeps it in place while the depth changes.
    const Eigen::Vector3d ray((centre.x() - m.camera.cx) / m.camera.fx,
                              (centre.y() - m.camera.cy) / m.camera.fy, 1.0);
    p.translation += ray * (z_new - z);
    const Eigen::Vector2d shift = mask_centre - centre;
    p.translation.x() += shift.x() * z_new / m.camera.fx;
    p.translation.y() += shift.y() * z_new / m.camera.fy;
  }
  return p;
}

ArticulatedModel coarse_model(const Preprocessed& pre, const PhaseOptions& options,
                              const Progress& progress, std::string* entry_out, bool* from_cache) {
  const json settings = phase_settings(options);
  const std::string entry = stage_entry(pre, "coarse", settings, options.preprocess.cache_dir);
  if (entry_out) *entry_out = entry;
  if (from_cache) *from_cache = false;
  if (options.reuse_cache && is_regular_file(entry + "/model.json") && is_regular_file(entry + "/coarse.json")) {
    try {
      ArticulatedModel m = load_model(entry);
      if (m.num_frames() == pre.footage.num_frames()) {
        if (from_cache) *from_cache = true;
        progress.report("coarse", 1, "reused the cached coarse model");
        return m;
      }
    } catch (const InputError&) {
      // damaged: computed again below
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  const Footage& footage = pre.footage;
  CoarseShape shape = build_coarse_shape(footage, options.coarse, progress.sub(0, 0.6));
  ArticulatedModel model = model_from_shape(shape, footage, options.skinning);
  const int c = model.canonical_frame;
  progress.report("coarse", 0.8, "root pose of every frame");
  // Outwards from the canonical frame, each frame starting from its neighbour's pose.
  model.poses[c] = align_root_to_mask(model, model.poses[c], footage.masks[c]);
  for (int t = c + 1; t < footage.num_frames(); ++t)
    model.poses[t] = align_root_to_mask(model, model.poses[t - 1], footage.masks[t]);
  for (int t = c - 1; t >= 0; --t)
    model.poses[t] = align_root_to_mask(model, model.poses[t + 1], footage.masks[t]);
  progress.check();

  json info = {{"canonical_frame", c},
               {"canonical_reason", shape.canonical.reason},
               {"endpoints", shape.skeletons2d[c].num_endpoints()},
               {"bones", model.skeleton.size()},
               {"vertices", model.num_vertices()},
               {"canonical_iou", silhouette_iou(model, c, footage.masks[c])},
               {"symmetric_pairs", model.symmetric_bones.size()},
               {"steps_s", shape.seconds},
               {"seconds", seconds_since(t0)}};
  AtomicFolder folder(entry);
  save_model(folder.path(), model);
  fs::create_directories(folder.file("debug"));
  cv::imwrite(folder.file("debug/skeleton2d.png"),
              draw_skeleton2d(footage.frames[c], shape.skeletons2d[c], shape.canonical_parts,
                              "canonical frame " + std::to_string(c)));
  char caption[96];
  std::snprintf(caption, sizeof caption, "coarse model, frame %d, IoU %.3f", c,
                info["canonical_iou"].get<double>());
  cv::imwrite(folder.file("debug/coarse_overlay.png"),
              draw_model_overlay(model, c, footage.frames[c], footage.masks[c], caption));
  write_text_atomic(folder.file("coarse.json"), info.dump(1));
  folder.commit();
  progress.report("coarse", 1, "coarse model ready");
  return model;
}

PhaseResult run_coarse(const PhaseOptions& options, const Progress& progress) {
  options.Check();
  const auto t0 = std::chrono::steady_clock::now();
  set_thread_count(options.preprocess.threads);
  const Preprocessed pre = preprocess(options.preprocess, progress);
  const auto t1 = std::chrono::steady_clock::now();
  std::string entry;
  bool from_cache = false;
  const ArticulatedModel model = coarse_model(pre, options, progress.sub(0, 0.95), &entry, &from_cache);
  const double coarse_s = seconds_since(t1);
  json info = json::parse(read_text(entry + "/coarse.json"));

  const json phases = {{"preprocess_s", pre.seconds}, {"coarse_s", coarse_s}};
  Bundle bundle = make_bundle(model, pre.footage, phases, phase_settings(options));
  progress.report("coarse", 0.97, "writing the bundle");
  write_bundle(options.out, bundle, [&](const std::string& folder) {
    if (!options.debug_pictures) return;
    fs::create_directories(folder + "/debug");
    for (const auto& name : {"skeleton2d.png", "coarse_overlay.png"})
      if (is_regular_file(entry + "/debug/" + name))
        fs::copy_file(entry + "/debug/" + name, folder + "/debug/" + name);
  });
  PhaseResult r;
  r.bundle = fs::absolute(options.out).lexically_normal().string();
  r.summary = info;
  r.summary["bundle"] = r.bundle;
  r.summary["frames"] = model.num_frames();
  r.summary["from_cache"] = from_cache;
  r.summary["phases"] = phases;
  r.summary["seconds"] = seconds_since(t0);
  progress.report("coarse", 1, "wrote " + r.bundle);
  return r;
}

}  // namespace s3o
