#include "s3o/fine/debug_pictures.h"

#include <gtest/gtest.h>

#include "s3o/core/error.h"
#include "s3o/fine/test_scenes.h"

namespace s3o {
namespace {

TEST(FineDebugPictures, OverlayTintsTheModelAndRejectsBadFrames) {
  const ArticulatedModel m = testing::quadruped_model(1);
  const Footage footage = testing::render_footage(m);
  const cv::Mat img = draw_model_overlay(footage.frames[0], footage.masks[0], m, 0);
  ASSERT_EQ(img.size(), footage.frames[0].size());
  cv::Mat diff;
  cv::absdiff(img, footage.frames[0], diff);
  cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
  // The tinted pixels are about the mask's.
  EXPECT_GT(cv::countNonZero(diff), 0.8 * cv::countNonZero(footage.masks[0]));
  EXPECT_THROW(draw_model_overlay(cv::Mat(10, 10, CV_8UC3), cv::Mat(), m, 0), InputError);
  EXPECT_THROW(draw_model_overlay(footage.frames[0], cv::Mat(), m, 1), InputError);
}

}  // namespace
}  // namespace s3o
