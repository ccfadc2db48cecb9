#include "s3o/pipeline/phases.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/core/testing.h"
#include "s3o/skeleton2d/test_shapes.h"

namespace fs = std::filesystem;

namespace s3o {
namespace {

PhaseOptions options_with_threads(int threads) {
  PhaseOptions o;
  o.preprocess.threads = threads;
  // Check() asks only that the footage and masks exist.
  o.preprocess.footage.footage = ::testing::TempDir();
  o.preprocess.footage.masks = ::testing::TempDir();
  o.out = "out";
  return o;
}

void expect_loss(const LossOptions& l, const std::string& type, double scale) {
  EXPECT_EQ(l.type, type);
  EXPECT_DOUBLE_EQ(l.scale, scale);
}

TEST(Phases, GivenMasksKeepEachFitsOwnSilhouetteLoss) {
  const PhaseOptions o = options_with_threads(3);
  const CoarseFitOptions fit = effective_coarse_fit(o);
  const FineOptions fine = effective_fine(o);
  expect_loss(fit.energy.silhouette_loss, o.coarse_fit.energy.silhouette_loss.type,
              o.coarse_fit.energy.silhouette_loss.scale);
  expect_loss(fine.energy.silhouette_loss, o.fine.energy.silhouette_loss.type,
              o.fine.energy.silhouette_loss.scale);
  expect_loss(fine.tracking.energy.silhouette_loss, o.fine.tracking.energy.silhouette_loss.type,
              o.fine.tracking.energy.silhouette_loss.scale);
  // The fits' own loss is not the box masks' one, else the test above shows nothing.
  EXPECT_NE(fine.energy.silhouette_loss.type, o.box_mask_silhouette_loss.type);
  EXPECT_EQ(fit.threads, 3);
  EXPECT_EQ(fine.threads, 3);
}

TEST(Phases, MasksFromABoxUseTheirLossInEveryFit) {
  PhaseOptions o = options_with_threads(2);
  o.masks_from_box = true;
  o.box_mask_silhouette_loss = {"soft_l1", 5.0};
  expect_loss(effective_coarse_fit(o).energy.silhouette_loss, "soft_l1", 5.0);
  const FineOptions fine = effective_fine(o);
  expect_loss(fine.energy.silhouette_loss, "soft_l1", 5.0);
  expect_loss(fine.tracking.energy.silhouette_loss, "soft_l1", 5.0);
  // The fine phase's push on the mesh outside the mask is scaled; nothing else changes.
  EXPECT_DOUBLE_EQ(fine.energy.outside, o.box_mask_outside * o.fine.energy.outside);
  EXPECT_DOUBLE_EQ(fine.tracking.energy.outside, o.box_mask_outside * o.fine.tracking.energy.outside);
  EXPECT_LT(fine.energy.outside, o.fine.energy.outside);
  EXPECT_DOUBLE_EQ(effective_coarse_fit(o).energy.outside, o.coarse_fit.energy.outside);
  EXPECT_EQ(fine.energy.flow_loss.type, o.fine.energy.flow_loss.type);
  EXPECT_DOUBLE_EQ(fine.energy.coverage, o.fine.energy.coverage);
  // The tracking retrieves no poses from such masks, unless asked to.
  EXPECT_GT(o.fine.tracking.retrieval.candidates, 0);
  EXPECT_EQ(fine.tracking.retrieval.candidates, 0);
  o.box_mask_retrieval = true;
  EXPECT_EQ(effective_fine(o).tracking.retrieval.candidates, o.fine.tracking.retrieval.candidates);
}

TEST(Phases, GivenMasksKeepTheOutsideWeight) {
  const PhaseOptions o = options_with_threads(2);
  const FineOptions fine = effective_fine(o);
  EXPECT_DOUBLE_EQ(fine.energy.outside, o.fine.energy.outside);
  EXPECT_DOUBLE_EQ(fine.tracking.energy.outside, o.fine.tracking.energy.outside);
  EXPECT_EQ(fine.tracking.retrieval.candidates, o.fine.tracking.retrieval.candidates);
}

TEST(Phases, TheMaskSourceIsPartOfTheSettings) {
  PhaseOptions o = options_with_threads(2);
  const nlohmann::json given = phase_settings(o);
  o.masks_from_box = true;
  const nlohmann::json box = phase_settings(o);
  EXPECT_EQ(given["masks_from_box"], false);
  EXPECT_EQ(box["masks_from_box"], true);
  EXPECT_EQ(box["silhouette_loss"], "cauchy 8");
  EXPECT_NE(given["silhouette_loss"], box["silhouette_loss"]);
  // The outside factor keys the box runs' results, and only theirs.
  EXPECT_FALSE(given.contains("box_mask_outside"));
  EXPECT_FALSE(given.contains("box_mask_retrieval"));
  EXPECT_EQ(box["box_mask_retrieval"], false);
  o.box_mask_outside = 0.25;
  EXPECT_NE(phase_settings(o), box);
  o.box_mask_outside = 0.5;
  o.box_mask_retrieval = true;
  EXPECT_NE(phase_settings(o), box);
}

// Check() refuses the options with an InputError that names `setting`.
void expect_refused(const PhaseOptions& o, const std::string& setting, double bad) {
  try {
    o.Check();
    ADD_FAILURE() << setting << " " << bad << " was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(setting), std::string::npos) << e.what();
  }
}

TEST(Phases, AnOutsideFactorOutOfRangeIsNamed) {
  PhaseOptions o = options_with_threads(2);
  for (const double bad : {-0.1, 1.5}) {
    o.box_mask_outside = bad;
    expect_refused(o, "box_mask_outside", bad);
  }
}

TEST(Phases, ABadBoxMaskLossIsNamed) {
  PhaseOptions o = options_with_threads(2);
  EXPECT_NO_THROW(o.Check());
  o.box_mask_silhouette_loss = {"cauchy", -1.0};
  try {
    o.Check();
    FAIL() << "a negative scale was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("box_mask_silhouette_loss"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("scale"), std::string::npos) << e.what();
  }
}

TEST(Phases, ABadLiftMarginIsNamed) {
  PhaseOptions o = options_with_threads(2);
  for (const double bad : {-1.0, std::nan("")}) {
    o.lift_margin = bad;
    expect_refused(o, "lift_margin", bad);
  }
}

// A quadruped with thin legs walking right: its pairs as found have a far leg first, so
// the image cues order them otherwise (coarse/lift_test.cc), and there are two lifts.
void write_thin_legged_walk(const std::string& folder, int frames) {
  const cv::Size size(480, 300);
  fs::create_directories(folder + "/frames");
  fs::create_directories(folder + "/masks");
  for (int t = 0; t < frames; ++t) {
    const cv::Mat shift = (cv::Mat_<double>(2, 3) << 0.5, 0, 60 + 4 * t, 0, 0.5, 60);
    cv::Mat frame, mask;
    cv::warpAffine(testing_shapes::quadruped_frame(size, 0, 1, 5), frame, shift, size, cv::INTER_NEAREST,
                   cv::BORDER_CONSTANT, cv::Scalar(128, 128, 128));
    cv::warpAffine(testing_shapes::quadruped(size, 0, 1, 5), mask, shift, size, cv::INTER_NEAREST);
    char name[32];
    std::snprintf(name, sizeof name, "/%05d.png", t);
    cv::imwrite(folder + "/frames" + name, frame);
    cv::imwrite(folder + "/masks" + name, mask);
  }
}

PhaseOptions walk_options(const testing::TempDir& dir, const std::string& out) {
  PhaseOptions o;
  o.preprocess.footage.footage = dir / "clip/frames";
  o.preprocess.footage.masks = dir / "clip/masks";
  o.preprocess.cache_dir = dir / "cache";
  o.preprocess.threads = 2;
  o.coarse.mesh.target_vertices = 600;
  o.fine.epochs = 1;
  o.fine.rounds = 1;
  o.learn_skeleton = false;
  o.debug_pictures = false;
  o.out = dir / out;
  return o;
}

TEST(Phases, TheFinePhaseKeepsTheLiftThatAgreesBetter) {
  testing::TempDir dir;
  write_thin_legged_walk(dir / "clip", 4);
  std::vector<testing::Report> reports;
  const PhaseResult both = run_fine(walk_options(dir, "both"), testing::recording(&reports));
  const nlohmann::json& lifts = both.summary["lifts"];
  ASSERT_EQ(lifts.size(), 2u) << both.summary.dump();
  EXPECT_EQ(lifts[0]["near_legs_by_image"], false);  // the lift asked for first
  EXPECT_EQ(lifts[1]["near_legs_by_image"], true);
  EXPECT_GT(both.summary["coarse"]["pairs_reversed_by_image"].get<int>(), 0);
  const double a0 = lifts[0]["agreement"], a1 = lifts[1]["agreement"];
  EXPECT_GT(a0, 0);
  EXPECT_GT(a1, 0);
  EXPECT_NE(a0, a1);  // two different fits
  const bool other = a1 < a0 - PhaseOptions().lift_margin;
  EXPECT_EQ(lifts[1]["kept"], other);
  EXPECT_EQ(lifts[0]["kept"], !other);
  // The bundle says which lift it holds, and its summary is that fit's.
  const auto settings = nlohmann::json::parse(read_text(both.bundle + "/reconstruction.json"))["settings"];
  EXPECT_EQ(settings["near_legs_by_image"], other);
  EXPECT_EQ(settings["lift_hypotheses"], true);
  EXPECT_DOUBLE_EQ(both.summary["agreement"].get<double>(), other ? a1 : a0);
  // The messages say which lift reports: the second lift's coarse model, and both fits,
  // the first lift's fit before the second's, with the fine phase's bar never going back.
  const std::string first = "lift 1 of 2 (legs as found): ", second = "lift 2 of 2 (near legs by the image): ";
  auto starts = [](const testing::Report& r, const std::string& p) { return r.message.rfind(p, 0) == 0; };
  int second_coarse = 0, first_fine = 0, second_fine = 0;
  double last = 0;
  for (const testing::Report& r : reports) {
    if (r.phase == "coarse") {
      EXPECT_FALSE(starts(r, first)) << r.message;
      second_coarse += starts(r, second);
    }
    if (r.phase != "fine" || r.fraction >= 0.98) continue;  // the bundle's own lines
    EXPECT_GE(r.fraction, last) << r.message;
    last = r.fraction;
    if (starts(r, first)) {
      ++first_fine;
      EXPECT_EQ(second_fine, 0) << r.message;
    } else {
      EXPECT_TRUE(starts(r, second)) << r.message;
      ++second_fine;
    }
  }
  EXPECT_GT(second_coarse, 0);
  EXPECT_GT(first_fine, 0);
  EXPECT_GT(second_fine, 0);

  // A margin no fit can beat keeps the lift asked for; off, only that lift is fitted. Each
  // lift's fit is cached apart from these settings, so both runs reuse the first run's.
  PhaseOptions o = walk_options(dir, "margin");
  o.lift_margin = 1e9;
  const PhaseResult asked = run_fine(o);
  EXPECT_EQ(asked.summary["lifts"][0]["kept"], true);
  EXPECT_EQ(asked.summary["lifts"][1]["kept"], false);
  EXPECT_EQ(asked.summary["from_cache"], true);
  o = walk_options(dir, "one");
  o.lift_hypotheses = false;
  o.coarse.lift.near_by_image = true;
  reports.clear();
  const PhaseResult one = run_fine(o, testing::recording(&reports));
  ASSERT_EQ(one.summary["lifts"].size(), 1u);
  for (const testing::Report& r : reports) EXPECT_EQ(r.message.rfind("lift ", 0), std::string::npos) << r.message;
  EXPECT_FALSE(reports.empty());
  EXPECT_EQ(one.summary["lifts"][0]["near_legs_by_image"], true);
  EXPECT_EQ(one.summary["lifts"][0]["kept"], true);
  EXPECT_EQ(one.summary["from_cache"], true);
}

}  // namespace
}  // namespace s3o
