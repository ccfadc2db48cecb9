// s3o: the command line of the native library.
//
//   s3o PHASE --footage PATH --masks PATH --out DIR [--cache DIR] [--threads N] ...
//   s3o PHASE --footage PATH --box X0,Y0,X1,Y1 [--box-frame N] [--strokes FILE] --out DIR ...
//   s3o masks --footage PATH --box X0,Y0,X1,Y1 [--box-frame N] [--strokes FILE] --out MASK_DIR
//   s3o info PATH
//
// Exit codes: 0 success, 2 bad input (one sentence naming the file or setting),
// 1 internal failure, 130 cancelled (Ctrl-C).
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "s3o/bundle/bundle.h"
#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/core/progress.h"
#include "s3o/core/threads.h"
#include "s3o/pipeline/masks_cache.h"
#include "s3o/pipeline/phases.h"
#include "s3o/pipeline/preprocess.h"
#include "s3o/pipeline/report.h"
#include "s3o/segmentation/segmentation.h"
#include "s3o/segmentation/strokes.h"

using nlohmann::json;

namespace {

std::shared_ptr<s3o::CancelToken> g_cancel = std::make_shared<s3o::CancelToken>();

extern "C" void on_interrupt(int) {
  g_cancel->cancel();
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends the process at once
}

// A progress bar on a terminal, plain lines otherwise (logs, pipes, CI).
class Reporter {
 public:
  explicit Reporter(bool quiet) : tty_(::isatty(STDERR_FILENO)), quiet_(quiet) {}

  void operator()(const std::string& phase, double fraction, const std::string& message) {
    if (quiet_) return;
    const int percent = static_cast<int>(fraction * 100 + 0.5);
    if (tty_) {
      const int width = 30, filled = static_cast<int>(fraction * width + 0.5);
      std::fprintf(stderr, "\r%-11s [%s%s] %3d%% %-40.40s", phase.c_str(),
                   std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(),
                   percent, message.c_str());
      if (fraction >= 1) std::fprintf(stderr, "\n");
      std::fflush(stderr);
    } else {
      if (log_.take(phase, percent)) std::fprintf(stderr, "%s %3d%% %s\n", phase.c_str(), percent, message.c_str());
    }
  }
  void finish() {
    if (tty_ && !quiet_) std::fprintf(stderr, "\n");
  }

 private:
  bool tty_, quiet_;
  s3o::ProgressLog log_;
};

// "X0,Y0,X1,Y1" (original pixels) as numbers; InputError naming --box.
std::vector<double> parse_box(const std::string& text) {
  std::vector<double> v;
  std::stringstream s(text);
  std::string part;
  while (std::getline(s, part, ',')) {
    try {
      size_t used = 0;
      v.push_back(std::stod(part, &used));
      if (part.find_first_not_of(" \t", used) != std::string::npos) throw std::invalid_argument(part);
    } catch (const std::exception&) {
      v.clear();
      break;
    }
  }
  if (v.size() != 4)
    throw s3o::InputError("the box '" + text +
                          "' must be four numbers X0,Y0,X1,Y1 (pixels of the original frames)");
  return v;
}

s3o::FlowOptions flow_options(const std::string& method, const std::string& dis_preset) {
  s3o::FlowOptions f;
  f.method = method;
  f.dis_preset = dis_preset;
  return f;
}

const char* const kStrokesHelp =
    "JSON file of strokes correcting the masks: a list of {\"frame\": N, \"points\": [[x, y], ...], "
    "\"foreground\": true|false, \"radius\": R} (original pixels; false marks background)";

struct CommonArgs {
  std::string footage, masks, out, cache, flow = "dis", dis_preset = "medium";
  std::string box, strokes;
  int box_frame = 0;
  int threads = 0, working_size = s3o::FootageOptions().working_size,
      subject_size = s3o::FootageOptions().subject_size;
  double fps = 0;
  bool quiet = false, json_output = false;
  // Phase settings.
  int canonical_frame = -1, mesh_vertices = 2000, epochs = -1;
  double merge_threshold = s3o::SkeletonUpdateOptions().merge_threshold, rest_prior = 0;
  double texture = s3o::FineOptions::default_energy().texture;
  double limb_plane = s3o::FineOptions::default_energy().limb_plane;
  double midline_plane = s3o::FineOptions::default_energy().midline_plane;
  double laplacian = s3o::FineOptions::default_energy().laplacian;
  bool no_symmetry = false, fresh = false, no_debug = false, no_skeleton_update = false;
  bool near_legs_by_image = false, no_lift_hypotheses = false;

  s3o::SegmentationOptions segmentation_options() const {
    s3o::SegmentationOptions o = s3o::box_segmentation_options(parse_box(box), box_frame, working_size,
                                                               flow_options(flow, dis_preset));
    if (!strokes.empty()) o.strokes = s3o::read_strokes(strokes);
    return o;
  }

  // --masks, or the masks made from --box (and cached): the folder the phases read.
  void resolve_masks(const s3o::Progress& progress) {
    if (!masks.empty() && !box.empty())
      throw s3o::InputError("give either --masks or --box, not both");
    if (masks.empty() && box.empty())
      throw s3o::InputError(
          "give the subject's masks (--masks FOLDER) or a box around it on one frame "
          "(--box X0,Y0,X1,Y1 --box-frame N) to make them");
    if (box.empty()) return;
    s3o::set_thread_count(threads);
    masks = s3o::ensure_box_masks(footage, cache, segmentation_options(), progress).folder;
  }

  s3o::PreprocessOptions preprocess_options() const {
    s3o::PreprocessOptions o;
    o.footage.footage = footage;
    o.footage.masks = masks;
    o.footage.working_size = working_size;
    o.footage.subject_size = subject_size;
    if (fps > 0) o.footage.fps = fps;
    o.flow.method = flow;
    o.flow.dis_preset = dis_preset;
    o.cache_dir = cache;
    o.threads = threads;
    return o;
  }

  s3o::PhaseOptions phase_options() const {
    s3o::PhaseOptions o;
    o.preprocess = preprocess_options();
    o.coarse.canonical.frame = canonical_frame;
    o.coarse.mesh.target_vertices = mesh_vertices;
    o.coarse.lift.symmetry = !no_symmetry;
    o.coarse.lift.near_by_image = near_legs_by_image;
    o.lift_hypotheses = !no_lift_hypotheses;
    o.skeleton_update.merge_threshold = merge_threshold;
    o.fine.energy.rest_prior = rest_prior;
    o.fine.energy.texture = texture;
    o.fine.energy.limb_plane = limb_plane;
    o.fine.energy.midline_plane = midline_plane;
    o.fine.energy.laplacian = laplacian;
    o.learn_skeleton = !no_skeleton_update;
    o.masks_from_box = !box.empty();
    if (epochs >= 0) o.fine.epochs = epochs;
    o.out = out;
    o.reuse_cache = !fresh;
    o.debug_pictures = !no_debug;
    return o;
  }
};

void add_phase_options(CLI::App* cmd, CommonArgs& a) {
  cmd->add_option("--canonical-frame", a.canonical_frame,
                  "frame of the side view to start from (0-based), -1 = choose automatically")
      ->capture_default_str();
  cmd->add_option("--mesh-vertices", a.mesh_vertices, "vertices of the canonical mesh (about)")
      ->capture_default_str();
  cmd->add_flag("--no-symmetry", a.no_symmetry, "do not mirror symmetric limbs across the body");
  cmd->add_flag("--near-legs-by-image", a.near_legs_by_image,
                "lift the leg of each mirrored pair whose foot is lower and branch longer toward the "
                "camera (off: the first found; the fine phase tries the other as well unless "
                "--no-lift-hypotheses)");
  cmd->add_flag("--fresh", a.fresh, "recompute phase results even when the cache holds them");
  cmd->add_flag("--no-debug", a.no_debug, "no debug pictures in the bundle");
}

void add_fine_options(CLI::App* cmd, CommonArgs& a) {
  cmd->add_option("--merge-threshold", a.merge_threshold,
                  "skeleton granularity t_o: bones whose motion agrees above it merge "
                  "(0.99 fine, 0.95, 0.90 coarse)")
      ->capture_default_str();
  cmd->add_option("--rest-prior", a.rest_prior,
                  "hold each bone near its canonical pose where the footage does not show it "
                  "move (pixels per radian; 0 = off, 4 steadies the legs at some cost in fit)")
      ->capture_default_str();
  cmd->add_option("--texture", a.texture,
                  "weight of the vertex colours against the frames in the joint solve (pixels "
                  "per unit of colour difference; 0 = off)")
      ->capture_default_str();
  cmd->add_option("--limb-plane", a.limb_plane,
                  "hold the mirrored limbs' joints to bending in the body's plane of symmetry in "
                  "the joint solve (pixels per radian of rotation out of it; 0 = off)")
      ->capture_default_str();
  cmd->add_option("--midline-plane", a.midline_plane,
                  "the same for the bones without a mirror (spine, neck, head, tail): pixels per "
                  "radian of rotation out of the body's plane of symmetry; 0 = off (docs/BENCHMARKS.md "
                  "measures 15)")
      ->capture_default_str();
  cmd->add_option("--laplacian", a.laplacian,
                  "weight of the Laplacian of the shape's displacement in the joint solve (pixels per "
                  "canonical unit): it keeps the mesh smooth; 1 lets the fit fold the surface "
                  "(docs/BENCHMARKS.md measures 1)")
      ->capture_default_str();
  cmd->add_flag("--no-lift-hypotheses", a.no_lift_hypotheses,
                "fit from the lift asked for only; by default, where the image cues put another leg of "
                "a mirrored pair near the camera, the fine phase also runs from that lift and keeps "
                "the one that agrees better with the footage");
  cmd->add_option("--epochs", a.epochs, "most E-steps of the joint solve, fewer when the skeleton settles (-1 = the default)");
  cmd->add_flag("--no-skeleton-update", a.no_skeleton_update,
                "keep the coarse skeleton (no M-step between the E-steps)");
}

void add_common(CLI::App* cmd, CommonArgs& a, bool out_required) {
  cmd->add_option("--footage", a.footage, "video file or folder of frames (jpg, png)")->required();
  auto* masks = cmd->add_option("--masks", a.masks,
                                "folder of mask images (nonzero = subject) or a mask video");
  auto* box = cmd->add_option("--box", a.box,
                              "instead of --masks: a box X0,Y0,X1,Y1 (original pixels) around the "
                              "subject; the masks are made from it and cached");
  masks->excludes(box);
  cmd->add_option("--box-frame", a.box_frame, "the frame (0-based) the box is drawn on")
      ->capture_default_str()
      ->needs(box);
  cmd->add_option("--strokes", a.strokes, kStrokesHelp)->needs(box);
  auto* out = cmd->add_option("--out", a.out, out_required ? "bundle folder to write"
                                                           : "folder for a report (optional)");
  if (out_required) out->required();
  cmd->add_option("--cache", a.cache, "cache folder (default ~/.cache/s3o)");
  cmd->add_option("--threads", a.threads, "worker threads, 0 = all cores")->capture_default_str();
  cmd->add_option("--working-size", a.working_size,
                  "long side of the working resolution in pixels, 0 = original")
      ->capture_default_str();
  cmd->add_option("--subject-size", a.subject_size,
                  "raise the working resolution (up to the original) until the subject is at least "
                  "this many pixels across in nine frames of ten, 0 = never")
      ->capture_default_str();
  cmd->add_option("--fps", a.fps, "frame rate of a frame folder (a video's own rate is read)");
  cmd->add_option("--flow", a.flow, "optical flow: dis, farneback, deepflow, pcaflow, tvl1, rlof")
      ->capture_default_str();
  cmd->add_option("--dis-preset", a.dis_preset, "DIS preset: ultrafast, fast, medium")
      ->capture_default_str();
  cmd->add_flag("--quiet", a.quiet, "no progress output");
  cmd->add_flag("--json", a.json_output, "print the result as one JSON object");
}

int run_preprocess(CommonArgs a) {
  Reporter reporter(a.quiet);
  s3o::Progress progress(std::ref(reporter), g_cancel);
  a.resolve_masks(progress);
  const s3o::PreprocessOptions options = a.preprocess_options();
  s3o::Preprocessed p = s3o::preprocess(options, progress);
  reporter.finish();
  json summary = s3o::preprocess_summary(p);
  if (!a.out.empty()) s3o::write_preprocess_report(a.out, p);
  if (a.json_output) {
    std::cout << summary.dump() << std::endl;
  } else {
    std::cout << "preprocessed " << p.footage.num_frames() << " frames at "
              << p.footage.working_size.width << "x" << p.footage.working_size.height << " in "
              << p.seconds << " s" << (p.from_cache ? " (from the cache)" : "") << "\n"
              << "cache: " << p.cache_entry << std::endl;
  }
  return 0;
}

int run_phase(CommonArgs a, s3o::PhaseResult (*phase)(const s3o::PhaseOptions&,
                                                      const s3o::Progress&)) {
  Reporter reporter(a.quiet);
  s3o::Progress progress(std::ref(reporter), g_cancel);
  a.resolve_masks(progress);
  const s3o::PhaseResult r = phase(a.phase_options(), progress);
  reporter.finish();
  if (a.json_output) {
    std::cout << r.summary.dump() << std::endl;
  } else {
    std::cout << "bundle: " << r.bundle << "\n" << r.summary.dump(1) << std::endl;
  }
  return 0;
}

struct MaskArgs {
  std::string footage, box, strokes, out, flow = "dis", dis_preset = "medium";
  int box_frame = 0, threads = 0, working_size = 480;
  bool quiet = false, json_output = false;
};

int run_masks(const MaskArgs& a) {
  Reporter reporter(a.quiet);
  s3o::Progress progress(std::ref(reporter), g_cancel);
  s3o::SegmentationOptions o = s3o::box_segmentation_options(
      parse_box(a.box), a.box_frame, a.working_size, flow_options(a.flow, a.dis_preset));
  if (!a.strokes.empty()) o.strokes = s3o::read_strokes(a.strokes);
  s3o::require(a.threads >= 0 && a.threads <= 256,
               "the thread count must be between 0 (all cores) and 256");
  s3o::set_thread_count(a.threads);
  const json summary = s3o::write_box_masks(a.footage, a.out, o, progress);
  reporter.finish();
  if (a.json_output) {
    std::cout << summary.dump() << std::endl;
  } else {
    std::cout << "wrote " << summary["frames"].get<int>() << " masks to " << a.out << " in "
              << summary["seconds"].get<double>() << " s" << std::endl;
  }
  return 0;
}

int run_info(const std::string& path, bool json_output) {
  json info;
  if (s3o::is_regular_file(path + "/reconstruction.json")) {
    const s3o::Bundle b = s3o::read_bundle(path);
    s3o::validate_bundle(b);
    info = {{"kind", "bundle"},
            {"frames", b.num_frames()},
            {"vertices", b.num_vertices()},
            {"faces", b.faces.rows()},
            {"bones", b.num_bones()},
            {"image_size", {b.image_width, b.image_height}},
            {"phases", b.phases}};
  } else if (s3o::is_regular_file(path + "/meta.json")) {
    info = json::parse(s3o::read_text(path + "/meta.json"));
    info["kind"] = "preprocess cache entry";
    info.erase("frames");
  } else if (s3o::is_regular_file(path + "/preprocess.json")) {
    info = json::parse(s3o::read_text(path + "/preprocess.json"));
    info["kind"] = "preprocess report";
  } else {
    throw s3o::InputError(path + " is neither an S3O bundle nor a cache entry");
  }
  if (json_output) std::cout << info.dump() << std::endl;
  else std::cout << info.dump(2) << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"S3O: a rigged, animated 3D model from one video of an animal or a person"};
  app.require_subcommand(1);
  app.set_version_flag("--version", S3O_VERSION);

  CommonArgs pre;
  auto* preprocess = app.add_subcommand(
      "preprocess", "read footage and masks, compute optical flow, and cache them");
  add_common(preprocess, pre, false);

  CommonArgs coarse_args;
  auto* coarse = app.add_subcommand(
      "coarse", "the coarse phase: 2D skeletons, canonical frame, 3D skeleton, coarse shape");
  add_common(coarse, coarse_args, true);
  add_phase_options(coarse, coarse_args);

  CommonArgs fine_args, all_args;
  auto* fine = app.add_subcommand(
      "fine", "the motion and fine-shape phase with skeleton learning (after coarse)");
  add_common(fine, fine_args, true);
  add_phase_options(fine, fine_args);
  add_fine_options(fine, fine_args);
  auto* reconstruct = app.add_subcommand("reconstruct", "all phases, from footage to the bundle");
  add_common(reconstruct, all_args, true);
  add_phase_options(reconstruct, all_args);
  add_fine_options(reconstruct, all_args);

  MaskArgs mask_args;
  auto* masks = app.add_subcommand(
      "masks", "make a mask for every frame from a box around the subject on one frame");
  masks->add_option("--footage", mask_args.footage, "video file or folder of frames (jpg, png)")
      ->required();
  masks->add_option("--box", mask_args.box,
                    "box X0,Y0,X1,Y1 around the subject, in pixels of the original frames")
      ->required();
  masks->add_option("--box-frame", mask_args.box_frame, "the frame (0-based) the box is drawn on")
      ->capture_default_str();
  masks->add_option("--strokes", mask_args.strokes, kStrokesHelp);
  masks->add_option("--out", mask_args.out, "mask folder to write (%05d.png, 0/255)")->required();
  masks->add_option("--threads", mask_args.threads, "worker threads, 0 = all cores")
      ->capture_default_str();
  masks->add_option("--working-size", mask_args.working_size,
                    "long side of the working resolution in pixels, 0 = original")
      ->capture_default_str();
  masks->add_option("--flow", mask_args.flow,
                    "optical flow: dis, farneback, deepflow, pcaflow, tvl1, rlof")
      ->capture_default_str();
  masks->add_option("--dis-preset", mask_args.dis_preset, "DIS preset: ultrafast, fast, medium")
      ->capture_default_str();
  masks->add_flag("--quiet", mask_args.quiet, "no progress output");
  masks->add_flag("--json", mask_args.json_output, "print the result as one JSON object");

  std::string info_path;
  bool info_json = false;
  auto* info = app.add_subcommand("info", "describe a bundle or a cache entry");
  info->add_option("PATH", info_path, "bundle folder or cache entry")->required();
  info->add_flag("--json", info_json, "print one JSON object");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }

  std::signal(SIGINT, on_interrupt);
  try {
    if (*preprocess) return run_preprocess(pre);
    if (*coarse) return run_phase(coarse_args, &s3o::run_coarse);
    if (*fine) return run_phase(fine_args, &s3o::run_fine);
    if (*reconstruct) return run_phase(all_args, &s3o::run_reconstruct);
    if (*masks) return run_masks(mask_args);
    if (*info) return run_info(info_path, info_json);
  } catch (const s3o::Cancelled&) {
    std::cerr << "\ns3o: cancelled; nothing was written" << std::endl;
    return 130;
  } catch (const s3o::InputError& e) {
    std::cerr << "\ns3o: error: " << e.what() << std::endl;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "\ns3o: internal error: " << e.what() << std::endl;
    return 1;
  }
  return 1;
}
