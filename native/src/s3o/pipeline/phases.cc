#include "s3o/pipeline/phases.h"

#include <chrono>
#include <cmath>
#include <algorithm>
#include <filesystem>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/core/threads.h"
#include "s3o/pipeline/pictures.h"
#include "s3o/render/silhouette.h"
#include "s3o/skeleton_update/joint_positions.h"
#include "s3o/skeleton_update/skeleton_update.h"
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

// Copies the debug pictures of a phase's cache entry into the bundle's debug/ folder.
void copy_pictures(const std::string& entry, const std::string& folder) {
  if (!is_directory(entry + "/debug")) return;
  fs::create_directories(folder + "/debug");
  for (const auto& f : list_files(entry + "/debug"))
    fs::copy_file(f, folder + "/debug/" + fs::path(f).filename().string(),
                  fs::copy_options::overwrite_existing);
}

}  // namespace

void PhaseOptions::Check() const {
  preprocess.Check();
  coarse.Check();
  coarse_fit.Check();
  skinning.Check();
  fine.Check();
  skeleton_update.Check();
  try {
    box_mask_silhouette_loss.Check();
  } catch (const InputError& e) {
    throw InputError(std::string("box_mask_silhouette_loss: ") + e.what());
  }
  require(box_mask_outside >= 0 && box_mask_outside <= 1,
          "box_mask_outside must be between 0 and 1 (a factor on the fine phase's outside weight)");
  require(std::isfinite(lift_margin) && lift_margin >= 0,
          "lift_margin must be zero or more (how much better the other lift's agreement must be)");
  require(!out.empty(), "no output folder was given (--out)");
}

CoarseFitOptions effective_coarse_fit(const PhaseOptions& options) {
  CoarseFitOptions fit = options.coarse_fit;
  fit.threads = options.preprocess.threads;
  if (options.masks_from_box) fit.energy.silhouette_loss = options.box_mask_silhouette_loss;
  return fit;
}

FineOptions effective_fine(const PhaseOptions& options) {
  FineOptions fine = options.fine;
  fine.threads = options.preprocess.threads;
  if (options.masks_from_box) {
    fine.energy.silhouette_loss = options.box_mask_silhouette_loss;
    fine.tracking.energy.silhouette_loss = options.box_mask_silhouette_loss;
    fine.energy.outside *= options.box_mask_outside;
    fine.tracking.energy.outside *= options.box_mask_outside;
    if (!options.box_mask_retrieval) fine.tracking.retrieval.candidates = 0;
  }
  return fine;
}

namespace {

std::string silhouette_loss_name(const LossOptions& l) {
  std::ostringstream s;
  s << l.type << " " << l.scale;
  return s.str();
}

// What the coarse result depends on beyond the preprocessed inputs and the build.
json coarse_settings(const PhaseOptions& o) {
  const PreprocessOptions& p = o.preprocess;
  return {{"working_size", p.footage.working_size},
          {"subject_size", p.footage.subject_size},
          {"fps", p.footage.fps ? json(*p.footage.fps) : json(nullptr)},
          {"flow", p.flow.method},
          {"dis_preset", p.flow.dis_preset},
          {"canonical_frame", o.coarse.canonical.frame},
          {"mesh_vertices", o.coarse.mesh.target_vertices},
          {"symmetry", o.coarse.lift.symmetry},
          {"near_legs_by_image", o.coarse.lift.near_by_image},
          {"threads", p.threads},
          {"masks_from_box", o.masks_from_box},
          {"silhouette_loss", silhouette_loss_name(effective_coarse_fit(o).energy.silhouette_loss)},
          {"version", S3O_VERSION}};
}

}  // namespace

json phase_settings(const PhaseOptions& o) {
  json s = coarse_settings(o);
  s["epochs"] = o.fine.epochs;
  s["learn_skeleton"] = o.learn_skeleton;
  s["merge_threshold"] = o.skeleton_update.merge_threshold;
  s["rest_prior"] = o.fine.energy.rest_prior;
  s["texture"] = o.fine.energy.texture;
  s["limb_plane"] = o.fine.energy.limb_plane;
  s["midline_plane"] = o.fine.energy.midline_plane;
  s["laplacian"] = o.fine.energy.laplacian;
  s["upsample_epoch"] = o.upsample_epoch;
  s["aim_leaves"] = o.learn_skeleton && o.skeleton_update.aim_leaves;
  if (o.masks_from_box) {
    s["box_mask_outside"] = o.box_mask_outside;
    s["box_mask_retrieval"] = o.box_mask_retrieval;
  }
  s["lift_hypotheses"] = o.lift_hypotheses;
  if (o.lift_hypotheses) s["lift_margin"] = o.lift_margin;
  return s;
}

ArticulatedModel coarse_model(const Preprocessed& pre, const PhaseOptions& options,
                              const Progress& progress, std::string* entry_out, bool* from_cache) {
  const json settings = coarse_settings(options);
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
  CoarseShape shape = build_coarse_shape(footage, options.coarse, progress.sub(0, 0.4));
  ArticulatedModel model = coarse_model_from_shape(shape, footage, options.skinning);
  CoarseFitOptions fit = effective_coarse_fit(options);
  use_coarse_parts(shape, &fit);
  model = fit_coarse_model(model, footage, pre.flow, fit, progress.sub(0.4, 0.95));
  const int c = model.canonical_frame;
  progress.check();

  json info = {{"canonical_frame", c},
               {"canonical_reason", shape.canonical.reason},
               // the side views it was chosen among (scripts/bench's canonical section lifts each)
               {"canonical_candidates", shape.canonical.candidates},
               {"endpoints", shape.skeletons2d[c].num_endpoints()},
               {"bones", model.skeleton.size()},
               {"vertices", model.num_vertices()},
               {"canonical_iou", silhouette_iou(model, c, footage.masks[c])},
               {"symmetric_pairs", model.symmetric_bones.size()},
               {"pairs_reversed_by_image", shape.lifted.pairs_reversed_by_image},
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
    if (options.debug_pictures) copy_pictures(entry, folder);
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

namespace {

// Frames for debug pictures: the canonical frame and five spread over the clip.
std::vector<int> picture_frames(int T, int canonical) {
  std::vector<int> frames = {canonical};
  for (int k = 0; k < 5; ++k) {
    const int t = T > 1 ? static_cast<int>(std::lround(k * (T - 1) / 4.0)) : 0;
    if (std::find(frames.begin(), frames.end(), t) == frames.end()) frames.push_back(t);
  }
  std::sort(frames.begin(), frames.end());
  return frames;
}

// The fine model, from the cache when it holds one for these inputs, settings and build.
ArticulatedModel fine_model(const Preprocessed& pre, const ArticulatedModel& coarse,
                            const std::string& coarse_entry, const PhaseOptions& options,
                            const Progress& progress, std::string* entry_out, bool* from_cache) {
  json settings = phase_settings(options);
  settings["coarse_entry"] = fs::path(coarse_entry).filename().string();
  // One lift's fit does not depend on whether the other is tried: the same entry serves both.
  settings.erase("lift_hypotheses");
  settings.erase("lift_margin");
  const std::string entry = stage_entry(pre, "fine", settings, options.preprocess.cache_dir);
  *entry_out = entry;
  *from_cache = false;
  if (options.reuse_cache && is_regular_file(entry + "/model.json") &&
      is_regular_file(entry + "/fine.json")) {
    try {
      ArticulatedModel m = load_model(entry);
      if (m.num_frames() == pre.footage.num_frames()) {
        *from_cache = true;
        progress.report("fine", 1, "reused the cached reconstruction");
        return m;
      }
    } catch (const InputError&) {
      // damaged: computed again below
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  const Footage& footage = pre.footage;
  FineOptions fine = effective_fine(options);
  auto last_update = std::make_shared<SkeletonUpdateResult>();
  int updates = 0;
  if (options.learn_skeleton) {
    SkeletonUpdateOptions su = options.skeleton_update;
    su.debug_frames = picture_frames(footage.num_frames(), coarse.canonical_frame);
    auto hook = skeleton_update_hook(footage, pre.flow, su, options.upsample_epoch, last_update,
                                     progress);
    fine.skeleton_update = [hook, &updates](ArticulatedModel& m, int epoch) {
      ++updates;
      return hook(m, epoch);
    };
  }
  FineReport report;
  ArticulatedModel model = fit_motion_and_shape(coarse, footage, pre.flow, fine, progress, &report);
  // The learned rig's leaves end at the tips of their parts (the posed mesh is unchanged).
  if (options.learn_skeleton && options.skeleton_update.aim_leaves)
    model = aim_leaves(model, options.skeleton_update);

  std::vector<double> ious(footage.num_frames());
  for (int t = 0; t < footage.num_frames(); ++t) ious[t] = silhouette_iou(model, t, footage.masks[t]);
  double mean_iou = 0;
  for (double v : ious) mean_iou += v / std::max<size_t>(1, ious.size());
  json info = {{"bones", model.skeleton.size()},
               {"bones_coarse", coarse.skeleton.size()},
               {"vertices", model.num_vertices()},
               {"focal", model.camera.fx},
               {"mean_iou", mean_iou},
               {"min_iou", *std::min_element(ious.begin(), ious.end())},
               {"mean_flow_error", report.mean_flow_error},
               {"agreement", report.agreement},
               {"tracking_s", report.tracking_seconds},
               {"joint_s", report.joint_seconds},
               {"render_s", report.render_seconds},
               {"build_s", report.build_seconds},
               {"solve_s", report.solve_seconds},
               {"hypotheses_tried", report.hypotheses_tried},
               {"hypotheses_taken", report.hypotheses_taken},
               {"retrievals_tried", report.retrievals_tried},
               {"retrievals_taken", report.retrievals_taken},
               {"skeleton_updates", updates},
               {"model_updates", report.model_updates},
               {"skeleton_changes", report.skeleton_changes},
               {"epochs_run", report.epochs_run},
               {"skeleton_settled_after", report.settled_after},
               {"resamplings", report.resamplings},
               {"seconds", seconds_since(t0)}};
  json stages = json::array();
  for (const FineStage& st : report.stages)
    stages.push_back({{"stage", st.name}, {"mean_iou", st.mean_iou}, {"canonical_iou", st.canonical_iou}});
  info["stages"] = stages;  // the working resolution's IoU, where the fit gained or lost
  if (updates > 0) info["last_skeleton_update"] = last_update->summary();

  AtomicFolder folder(entry);
  save_model(folder.path(), model);
  fs::create_directories(folder.file("debug"));
  for (int t : picture_frames(footage.num_frames(), model.canonical_frame)) {
    char name[64], caption[96];
    std::snprintf(name, sizeof name, "debug/fine_%05d.png", t);
    std::snprintf(caption, sizeof caption, "frame %d, IoU %.3f", t, ious[t]);
    cv::imwrite(folder.file(name), draw_model_overlay(model, t, footage.frames[t], footage.masks[t], caption));
  }
  for (const DebugPicture& p : last_update->pictures)
    cv::imwrite(folder.file("debug/" + p.name), p.image);
  write_text_atomic(folder.file("fine.json"), info.dump(1));
  folder.commit();
  progress.report("fine", 1, "reconstruction ready");
  return model;
}

// One lift's coarse and fine results.
struct LiftRun {
  PhaseOptions options;
  std::string coarse_entry, fine_entry;
  bool fine_cached = false;
  double coarse_s = 0, fine_s = 0;
  ArticulatedModel coarse, model;
  json coarse_info, fine_info;  // coarse.json and fine.json of the entries
};

}  // namespace

PhaseResult run_fine(const PhaseOptions& options, const Progress& progress) {
  options.Check();
  const auto t0 = std::chrono::steady_clock::now();
  set_thread_count(options.preprocess.threads);
  const Preprocessed pre = preprocess(options.preprocess, progress);

  // The lift asked for, and the other where the image cues order some pair differently.
  std::vector<LiftRun> runs(1);
  runs[0].options = options;
  // With two lifts, their messages say which lift reports (the coarse phase runs twice).
  auto lift_label = [&](size_t k) {
    return "lift " + std::to_string(k + 1) + " of 2 (" +
           (runs[k].options.coarse.lift.near_by_image ? "near legs by the image" : "legs as found") + "): ";
  };
  auto coarse_of = [&](LiftRun& r, const Progress& p) {
    const auto t1 = std::chrono::steady_clock::now();
    r.coarse = coarse_model(pre, r.options, p, &r.coarse_entry, nullptr);
    r.coarse_s = seconds_since(t1);
    r.coarse_info = json::parse(read_text(r.coarse_entry + "/coarse.json"));
  };
  coarse_of(runs[0], progress);
  if (options.lift_hypotheses && runs[0].coarse_info.value("pairs_reversed_by_image", 0) > 0) {
    runs.emplace_back();
    runs[1].options = options;
    runs[1].options.coarse.lift.near_by_image = !options.coarse.lift.near_by_image;
    coarse_of(runs[1], progress.prefixed(lift_label(1)));
  }
  const double share = 0.97 / runs.size();
  for (size_t k = 0; k < runs.size(); ++k) {
    LiftRun& r = runs[k];
    const auto t1 = std::chrono::steady_clock::now();
    const Progress sub = progress.sub(k * share, (k + 1) * share, "fine");
    r.model = fine_model(pre, r.coarse, r.coarse_entry, r.options,
                         runs.size() > 1 ? sub.prefixed(lift_label(k)) : sub, &r.fine_entry, &r.fine_cached);
    r.fine_s = seconds_since(t1);
    r.fine_info = json::parse(read_text(r.fine_entry + "/fine.json"));
  }
  size_t kept = 0;
  if (runs.size() > 1 && runs[1].fine_info.value("agreement", 0.0) <
                             runs[0].fine_info.value("agreement", 0.0) - options.lift_margin)
    kept = 1;
  const LiftRun& best = runs[kept];
  const ArticulatedModel& model = best.model;

  double coarse_s = 0, fine_s = 0;
  for (const LiftRun& r : runs) coarse_s += r.coarse_s, fine_s += r.fine_s;
  const json phases = {{"preprocess_s", pre.seconds}, {"coarse_s", coarse_s}, {"fine_s", fine_s}};
  Bundle bundle = make_bundle(model, pre.footage, phases, phase_settings(best.options));
  progress.report("fine", 0.98, "writing the bundle");
  write_bundle(options.out, bundle, [&](const std::string& folder) {
    if (!options.debug_pictures) return;
    copy_pictures(best.coarse_entry, folder);
    copy_pictures(best.fine_entry, folder);
  });
  PhaseResult r;
  r.bundle = fs::absolute(options.out).lexically_normal().string();
  r.summary = best.fine_info;
  r.summary["coarse"] = best.coarse_info;
  json lifts = json::array();
  for (size_t k = 0; k < runs.size(); ++k)
    lifts.push_back({{"near_legs_by_image", runs[k].options.coarse.lift.near_by_image},
                     {"agreement", runs[k].fine_info.value("agreement", 0.0)},
                     {"mean_iou", runs[k].fine_info.value("mean_iou", 0.0)},
                     {"mean_flow_error", runs[k].fine_info.value("mean_flow_error", 0.0)},
                     {"kept", k == kept}});
  r.summary["lifts"] = lifts;
  r.summary["canonical_frame"] = model.canonical_frame;
  r.summary["bundle"] = r.bundle;
  r.summary["frames"] = model.num_frames();
  bool cached = true;
  for (const LiftRun& run : runs) cached = cached && run.fine_cached;
  r.summary["from_cache"] = cached;
  r.summary["phases"] = phases;
  r.summary["seconds"] = seconds_since(t0);
  progress.report("fine", 1, "wrote " + r.bundle);
  return r;
}

PhaseResult run_reconstruct(const PhaseOptions& options, const Progress& progress) {
  return run_fine(options, progress);
}

}  // namespace s3o
