#include "s3o/pipeline/preprocess.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/core/testing.h"
#include "s3o/pipeline/report.h"

namespace fs = std::filesystem;

namespace s3o {
namespace {

PreprocessOptions options_for(const testing::TempDir& dir) {
  PreprocessOptions o;
  o.footage.footage = dir / "clip/frames";
  o.footage.masks = dir / "clip/masks";
  o.footage.working_size = 96;
  o.cache_dir = dir / "cache";
  o.threads = 2;
  return o;
}

}  // namespace

TEST(Preprocess, SecondRunReusesTheCache) {
  testing::TempDir dir;
  testing::write_moving_disc(dir / "clip", 5, cv::Size(192, 108), 4);
  const PreprocessOptions o = options_for(dir);
  std::vector<double> fractions;
  Progress progress([&](const std::string&, double f, const std::string&) { fractions.push_back(f); },
                    std::make_shared<CancelToken>());
  const Preprocessed first = preprocess(o, progress);
  EXPECT_FALSE(first.from_cache);
  EXPECT_TRUE(is_regular_file(first.cache_entry + "/meta.json"));
  EXPECT_TRUE(is_regular_file(first.cache_entry + "/flow_forward.npy"));
  ASSERT_FALSE(fractions.empty());
  EXPECT_DOUBLE_EQ(fractions.back(), 1.0);
  for (size_t i = 1; i < fractions.size(); ++i) EXPECT_GE(fractions[i], fractions[i - 1] - 1e-9);

  const Preprocessed second = preprocess(o);
  EXPECT_TRUE(second.from_cache);
  EXPECT_EQ(second.cache_entry, first.cache_entry);
  ASSERT_EQ(second.flow.forward.size(), 4u);
  EXPECT_EQ(cv::norm(second.flow.forward[2], first.flow.forward[2], cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(second.footage.masks[4], first.footage.masks[4], cv::NORM_INF), 0);
  EXPECT_EQ(second.footage.frame_names, first.footage.frame_names);
  EXPECT_EQ(second.footage.bboxes[3], first.footage.bboxes[3]);
  EXPECT_DOUBLE_EQ(second.footage.scale, first.footage.scale);

  // Other settings are another entry.
  PreprocessOptions other = o;
  other.flow.method = "farneback";
  EXPECT_NE(preprocess_cache_entry(other), first.cache_entry);
  // So are other inputs.
  cv::imwrite(dir / "clip/masks/00001.png", cv::Mat::ones(108, 192, CV_8UC1) * 255);
  EXPECT_NE(preprocess_cache_entry(o), first.cache_entry);
}

TEST(Preprocess, DamagedEntryIsComputedAgain) {
  testing::TempDir dir;
  testing::write_moving_disc(dir / "clip", 3, cv::Size(96, 64));
  const PreprocessOptions o = options_for(dir);
  const Preprocessed first = preprocess(o);
  fs::resize_file(first.cache_entry + "/flow_forward.npy", 100);
  const Preprocessed again = preprocess(o);
  EXPECT_FALSE(again.from_cache);
  EXPECT_TRUE(preprocess(o).from_cache);
}

TEST(Preprocess, CancelledRunLeavesNoEntry) {
  testing::TempDir dir;
  testing::write_moving_disc(dir / "clip", 4, cv::Size(96, 64));
  const PreprocessOptions o = options_for(dir);
  auto token = std::make_shared<CancelToken>();
  int calls = 0;
  Progress progress([&](const std::string&, double, const std::string&) {
    if (++calls == 3) token->cancel();
  }, token);
  EXPECT_THROW(preprocess(o, progress), Cancelled);
  EXPECT_FALSE(fs::exists(preprocess_cache_entry(o)));
  if (fs::exists(o.cache_dir)) EXPECT_TRUE(fs::is_empty(o.cache_dir));
}

TEST(Preprocess, ReportFolderHoldsSummaryAndPictures) {
  testing::TempDir dir;
  testing::write_moving_disc(dir / "clip", 4, cv::Size(96, 64));
  const Preprocessed p = preprocess(options_for(dir));
  write_preprocess_report(dir / "report", p);
  EXPECT_TRUE(is_regular_file(dir / "report/preprocess.json"));
  EXPECT_TRUE(is_regular_file(dir / "report/debug/flow_00000.png"));
  const auto summary = preprocess_summary(p);
  EXPECT_EQ(summary["frames"], 4);
  EXPECT_GT(summary["flow_reliable_on_subject"].get<double>(), 0.5);
}

}  // namespace s3o
