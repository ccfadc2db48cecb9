#include "s3o/pipeline/phases.h"

#include <gtest/gtest.h>

#include "s3o/core/error.h"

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
}

TEST(Phases, GivenMasksKeepTheOutsideWeight) {
  const PhaseOptions o = options_with_threads(2);
  const FineOptions fine = effective_fine(o);
  EXPECT_DOUBLE_EQ(fine.energy.outside, o.fine.energy.outside);
  EXPECT_DOUBLE_EQ(fine.tracking.energy.outside, o.fine.tracking.energy.outside);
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
  o.box_mask_outside = 0.25;
  EXPECT_NE(phase_settings(o), box);
}

TEST(Phases, AnOutsideFactorOutOfRangeIsNamed) {
  PhaseOptions o = options_with_threads(2);
  for (const double bad : {-0.1, 1.5}) {
    o.box_mask_outside = bad;
    try {
      o.Check();
      FAIL() << "box_mask_outside " << bad << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("box_mask_outside"), std::string::npos) << e.what();
    }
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

}  // namespace
}  // namespace s3o
