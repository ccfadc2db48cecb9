#include "s3o/fine/motion_and_shape.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "s3o/bundle/bundle.h"
#include "s3o/coarse/coarse_fit.h"
#include "s3o/core/error.h"
#include "s3o/fine/test_scenes.h"
#include "s3o/pipeline/preprocess.h"

namespace s3o {
namespace {

using testing::model_iou;
using testing::quadruped_model;
using testing::render_footage;

// A walk: the root moves right and the legs swing, frame by frame.
ArticulatedModel walking_truth(int T) {
  ArticulatedModel m = quadruped_model(T);
  m.canonical_frame = 0;
  const int B = m.skeleton.size();
  for (int t = 0; t < T; ++t) {
    FramePose& p = m.poses[t];
    p.translation.x() += 0.02 * t;
    for (int b = 1; b < B; ++b) {
      const std::string& name = m.skeleton.bones[b].name;
      if (name.rfind("pair", 0) != 0) continue;  // the symmetric limbs
      const double side = name.back() == 'L' ? 1.0 : -1.0;
      p.rotations.row(b) << 0, 0, side * 0.25 * std::sin(0.5 * t);
    }
  }
  return m;
}

TEST(FineMotionAndShape, FollowsASyntheticWalk) {
  const int T = 6;
  const ArticulatedModel truth = walking_truth(T);
  const Footage footage = render_footage(truth);
  const Flow flow = testing::exact_flow(truth);
  ArticulatedModel start = truth;
  for (int t = 0; t < T; ++t) start.poses[t] = truth.poses[0];
  FineOptions options;
  options.epochs = 2;
  options.rounds = 2;
  options.threads = 2;
  FineReport report;
  const ArticulatedModel fitted = fit_motion_and_shape(start, footage, flow, options, {}, &report);
  double worst = 1;
  for (int t = 0; t < T; ++t) worst = std::min(worst, model_iou(fitted, footage, t));
  EXPECT_GE(worst, 0.9) << "mean " << report.mean_iou;
  // The posed vertices follow the truth's (same mesh until a resampling).
  if (fitted.num_vertices() == truth.num_vertices()) {
    double err = 0;
    for (int t = 0; t < T; ++t) err += (posed_vertices(fitted, t) - posed_vertices(truth, t)).rowwise().norm().mean();
    const double extent = (truth.vertices.colwise().maxCoeff() - truth.vertices.colwise().minCoeff()).norm();
    EXPECT_LT(err / T, 0.05 * extent);
  }
}

FineOptions quick_options() {
  FineOptions o;
  o.epochs = 2;
  o.rounds = 1;
  o.threads = 2;
  return o;
}

// Degenerate frames: an empty mask, a mask of a few pixels, and the subject walking out
// of the image. The fit must go through with finite poses, and the bundle must validate.
TEST(FineMotionAndShape, DegenerateFramesGiveNoNaNAndAValidBundle) {
  const int T = 6;
  ArticulatedModel truth = walking_truth(T);
  truth.poses[5].translation.x() += 1.2;  // mostly out of the image on the right
  Footage footage = render_footage(truth);
  footage.masks[2].setTo(0);                                           // empty
  footage.masks[3].setTo(0);
  cv::rectangle(footage.masks[3], cv::Rect(150, 100, 2, 2), 255, cv::FILLED);  // tiny
  const Flow flow = testing::exact_flow(truth);
  ArticulatedModel start = truth;
  for (int t = 0; t < T; ++t) start.poses[t] = truth.poses[0];
  FineOptions options = quick_options();
  int epochs_seen = 0;
  options.skeleton_update = [&](ArticulatedModel& m, int epoch) {
    EXPECT_EQ(m.num_frames(), T);
    EXPECT_EQ(epoch, epochs_seen);
    ++epochs_seen;
    return false;
  };
  FineReport report;
  const ArticulatedModel fitted = fit_motion_and_shape(start, footage, flow, options, {}, &report);
  EXPECT_EQ(epochs_seen, options.epochs - 1);  // between epochs
  for (int t = 0; t < T; ++t) {
    EXPECT_TRUE(fitted.poses[t].translation.allFinite()) << t;
    EXPECT_TRUE(fitted.poses[t].rotations.allFinite()) << t;
    EXPECT_TRUE(posed_vertices(fitted, t).allFinite()) << t;
  }
  EXPECT_TRUE(fitted.vertices.allFinite());
  EXPECT_TRUE(std::isfinite(fitted.camera.fx) && fitted.camera.fx > 0);
  EXPECT_GT(model_iou(fitted, footage, 1), 0.85);
  const Bundle bundle = make_bundle(fitted, footage, {{"fine_s", 1.0}}, {});
  EXPECT_NO_THROW(validate_bundle(bundle));
}

TEST(FineMotionAndShape, CancelStopsTheSolve) {
  const ArticulatedModel truth = walking_truth(4);
  const Footage footage = render_footage(truth);
  const Flow flow = testing::exact_flow(truth);
  auto token = std::make_shared<CancelToken>();
  int calls = 0;
  std::string last;
  Progress progress([&](const std::string& phase, double, const std::string& message) {
    EXPECT_EQ(phase, "fine");
    last = message;
    if (++calls == 3) token->cancel();
  }, token);
  EXPECT_THROW(fit_motion_and_shape(truth, footage, flow, quick_options(), progress), Cancelled);
  EXPECT_EQ(calls, 3) << last;  // nothing reported after the cancel
  // Inside a single Ceres solve: the iteration callback aborts it.
  FitState state = make_fit_state(truth);
  const Observations obs = make_observations(footage, flow);
  auto token2 = std::make_shared<CancelToken>();
  Progress cancelled([&](const std::string&, double, const std::string&) { token2->cancel(); }, token2);
  ProgressClock clock(cancelled, "fine", 0.0);
  SolveRequest request;
  request.frames = {0, 1, 2, 3};
  request.max_iterations = 50;
  EXPECT_THROW(solve_energy(state, obs, FineOptions::default_energy(), request, &clock), Cancelled);
}

TEST(FineMotionAndShape, SameInputSameResult) {
  const ArticulatedModel truth = walking_truth(4);
  const Footage footage = render_footage(truth);
  const Flow flow = testing::exact_flow(truth);
  ArticulatedModel start = truth;
  for (int t = 0; t < 4; ++t) start.poses[t] = truth.poses[0];
  const ArticulatedModel a = fit_motion_and_shape(start, footage, flow, quick_options());
  const ArticulatedModel b = fit_motion_and_shape(start, footage, flow, quick_options());
  EXPECT_EQ(a.vertices, b.vertices);
  for (int t = 0; t < 4; ++t) {
    EXPECT_EQ(a.poses[t].rotations, b.poses[t].rotations);
    EXPECT_EQ(a.poses[t].translation, b.poses[t].translation);
  }
  EXPECT_EQ(a.camera.fx, b.camera.fx);
}

TEST(FineMotionAndShape, BadInputsAreClearErrors) {
  FineOptions o;
  o.warmup_epochs = o.epochs + 1;
  EXPECT_THROW(o.Check(), InputError);
  o = FineOptions();
  o.energy.flow = -1;
  EXPECT_THROW(o.Check(), InputError);
  const ArticulatedModel m = walking_truth(3);
  Footage footage = render_footage(m);
  footage.masks[m.canonical_frame].setTo(0);
  EXPECT_THROW(fit_motion_and_shape(m, footage, Flow{}), InputError);
  const Footage shorter = render_footage(walking_truth(2));
  EXPECT_THROW(fit_motion_and_shape(m, shorter, Flow{}), InputError);
}

// On DAVIS (S3O_DAVIS_TESTS=1, S3O_DAVIS_SEQUENCE=dog|goat|...; minutes): the whole
// pipeline, with the bundle written to $S3O_DAVIS_OUT/<sequence> (default /tmp/s3o-fine)
// for scripts/evaluate.
TEST(FineMotionAndShape, DavisPipeline) {
  if (!std::getenv("S3O_DAVIS_TESTS")) GTEST_SKIP() << "set S3O_DAVIS_TESTS=1 to run the DAVIS clips";
  const std::string root = std::string(S3O_SHARED_DATA) + "/davis";
  if (!std::filesystem::exists(root)) GTEST_SKIP() << "no " << root;
  const char* only = std::getenv("S3O_DAVIS_SEQUENCE");
  const char* out_dir = std::getenv("S3O_DAVIS_OUT");
  // S3O_CLIP_DIR: any clip in the DAVIS layout instead (e.g. a rendered one).
  const char* clip_dir = std::getenv("S3O_CLIP_DIR");
  std::vector<std::string> clips = {"dog", "goat", "libby", "breakdance", "horsejump-high"};
  if (clip_dir) clips = {std::filesystem::path(clip_dir).filename().string()};
  for (const std::string& seq : clips) {
    if (only && !clip_dir && seq != only) continue;
    const std::string folder = clip_dir ? std::string(clip_dir) : root + "/" + seq;
    const auto t0 = std::chrono::steady_clock::now();
    PreprocessOptions po;
    po.footage.footage = folder + "/frames";
    po.footage.masks = folder + "/masks";
    po.threads = 2;
    Preprocessed pre = preprocess(po);
    // S3O_MAX_FRAMES: only the first frames (to measure the cost per frame as clips grow).
    if (const char* max_frames = std::getenv("S3O_MAX_FRAMES")) {
      const int n = std::max(2, std::atoi(max_frames));
      if (n < pre.footage.num_frames()) {
        Footage& f = pre.footage;
        f.frames.resize(n);
        f.masks.resize(n);
        f.bboxes.resize(n);
        f.frame_names.resize(n);
        for (auto* v : {&pre.flow.forward, &pre.flow.backward, &pre.flow.forward_valid, &pre.flow.backward_valid})
          v->resize(n - 1);
      }
    }
    // S3O_RAW_MASKS: the masks as given (resized), without the footage's cleaning that
    // keeps only the largest component (which cuts an occluded subject in half).
    if (std::getenv("S3O_RAW_MASKS")) {
      std::vector<std::filesystem::path> files;
      for (const auto& e : std::filesystem::directory_iterator(po.footage.masks)) files.push_back(e.path());
      std::sort(files.begin(), files.end());
      for (int t = 0; t < pre.footage.num_frames() && t < static_cast<int>(files.size()); ++t) {
        cv::Mat m = cv::imread(files[t].string(), cv::IMREAD_GRAYSCALE), r;
        cv::resize(m, r, pre.footage.working_size, 0, 0, cv::INTER_AREA);
        pre.footage.masks[t] = r > 127;
      }
    }
    const auto t1 = std::chrono::steady_clock::now();
    // S3O_COARSE_CACHE: a folder where the coarse model of each clip is kept, so that runs
    // of the fine phase compare on the same start.
    const char* coarse_cache = std::getenv("S3O_COARSE_CACHE");
    const std::string cached = coarse_cache ? std::string(coarse_cache) + "/" + seq : std::string();
    ArticulatedModel coarse;
    if (!cached.empty() && std::filesystem::exists(cached + "/model.json")) {
      coarse = load_model(cached);
    } else {
      const CoarseShape shape = build_coarse_shape(pre.footage);
      CoarseFitOptions co;
      use_coarse_parts(shape, &co);
      co.threads = 2;
      coarse = fit_coarse_model(coarse_model_from_shape(shape, pre.footage), pre.footage, pre.flow, co);
      if (!cached.empty()) {
        std::filesystem::create_directories(cached);
        save_model(cached, coarse);
      }
    }
    const auto t2 = std::chrono::steady_clock::now();
    FineOptions fo;
    fo.threads = 2;
    if (std::getenv("EPOCHS")) fo.epochs = std::atoi(std::getenv("EPOCHS"));
    if (std::getenv("ROUNDS")) fo.rounds = std::atoi(std::getenv("ROUNDS"));
    // Experiment knobs: NAME=value overrides of the energy options.
    auto knob = [](const char* name, double* v) { if (std::getenv(name)) *v = std::atof(std::getenv(name)); };
    auto iknob = [](const char* name, int* v) { if (std::getenv(name)) *v = std::atoi(std::getenv(name)); };
    for (EnergyOptions* e : {&fo.energy, &fo.tracking.energy}) {
      iknob("RIGSTRIDE", &e->rigidity_stride);
      iknob("FLOWSTRIDE", &e->flow_stride);
      iknob("COVSTRIDE", &e->coverage_stride);
      knob("W_RIG", &e->rigidity);
      knob("W_FLOW", &e->flow);
      knob("W_COV", &e->coverage);
      knob("W_OUT", &e->outside);
      knob("W_LAP", &e->laplacian);
      knob("W_SYM", &e->symmetry);
      knob("W_SMOOTH_T", &e->smooth_translation);
      knob("W_SMOOTH_R", &e->smooth_rotation);
      knob("W_BONEVEL", &e->bone_velocity);
      knob("W_FOCAL", &e->focal_prior);
      knob("FLOWSCALE", &e->flow_loss.scale);
    }
    iknob("MOTION_IT", &fo.motion_iterations);
    iknob("SHAPE_IT", &fo.shape_iterations);
    iknob("WARMUP", &fo.warmup_epochs);
    iknob("RESAMPLE", &fo.resample_every);
    iknob("TRACK_ROUNDS", &fo.tracking.rounds);
    if (std::getenv("NOFOCAL")) fo.move_focal = false;
    if (std::getenv("NOHYP")) fo.tracking.hypotheses = false;
    if (std::getenv("HYP_MIRROR")) fo.tracking.hypothesis.mirror = true;
    if (std::getenv("HYP_TURN")) fo.tracking.hypothesis.turn = true;
    if (std::getenv("HYP_ALWAYS")) fo.tracking.hypothesis.always = true;
    FineReport report;
    Progress progress([&](const std::string& phase, double f, const std::string& m) {
      if (std::getenv("VERBOSE")) std::printf("  %s %.3f %s\n", phase.c_str(), f, m.c_str());
    }, std::make_shared<CancelToken>());
    const ArticulatedModel fine = fit_motion_and_shape(coarse, pre.footage, pre.flow, fo, progress, &report);
    auto extent = [](const ArticulatedModel& m) {
      const Eigen::RowVector3d e = m.vertices.colwise().maxCoeff() - m.vertices.colwise().minCoeff();
      char buf[96];
      std::snprintf(buf, sizeof buf, "%.3f x %.3f x %.3f", e.x(), e.y(), e.z());
      return std::string(buf);
    };
    std::printf("[ fine     ] %s: joint: render %.1f s, build %.1f s, ceres %.1f s; residuals motion %d, shape %d\n",
                seq.c_str(), report.render_seconds, report.build_seconds, report.solve_seconds,
                report.motion_residuals, report.shape_residuals);
    std::printf("[ fine     ] %s: canonical %d, extent coarse %s, fine %s, focal %.0f -> %.0f\n", seq.c_str(),
                coarse.canonical_frame, extent(coarse).c_str(), extent(fine).c_str(), coarse.camera.fx, fine.camera.fx);
    if (std::getenv("S3O_DAVIS_COARSE_BUNDLE"))
      write_bundle(std::string(out_dir ? out_dir : "/tmp/s3o-fine") + "/" + seq + "-coarse",
                   make_bundle(coarse, pre.footage, {}, {}));
    const auto t3 = std::chrono::steady_clock::now();
    auto s = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
    const std::string dir = std::string(out_dir ? out_dir : "/tmp/s3o-fine") + "/" + seq;
    std::filesystem::create_directories(std::filesystem::path(dir).parent_path());
    write_bundle(dir, make_bundle(fine, pre.footage, {{"preprocess_s", s(t0, t1)}, {"coarse_s", s(t1, t2)},
                                                      {"fine_s", s(t2, t3)}}, {}));
    std::printf("[ fine     ] %s: %d frames, mean IoU %.3f, preprocess %.1f s, coarse %.1f s, fine %.1f s "
                "(tracking %.1f, joint %.1f), hypotheses %d/%d, resamplings %d -> %s\n",
                seq.c_str(), pre.footage.num_frames(), report.mean_iou, s(t0, t1), s(t1, t2), s(t2, t3),
                report.tracking_seconds, report.joint_seconds, report.hypotheses_taken, report.hypotheses_tried,
                report.resamplings, dir.c_str());
  }
}

}  // namespace
}  // namespace s3o
