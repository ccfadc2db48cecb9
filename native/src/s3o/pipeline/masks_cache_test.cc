#include "s3o/pipeline/masks_cache.h"

#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/core/testing.h"
#include "s3o/pipeline/preprocess.h"
#include "s3o/segmentation/test_clips.h"

namespace fs = std::filesystem;

namespace s3o {
namespace {

struct Written {
  testing::SyntheticClip clip;
  SegmentationOptions options;
};

Written write_clip(const testing::TempDir& dir, int frames) {
  Written w{testing::moving_subject(frames, cv::Size(200, 140)), {}};
  fs::create_directories(dir / "frames");
  for (int i = 0; i < frames; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "frames/%05d.png", i);
    cv::imwrite(dir / name, w.clip.frames[i]);
  }
  const cv::Rect r = cv::boundingRect(w.clip.masks[0]);
  w.options.working_size = 0;
  w.options.box_x0 = r.x - 2, w.options.box_y0 = r.y - 2;
  w.options.box_x1 = r.x + r.width + 2, w.options.box_y1 = r.y + r.height + 2;
  return w;
}

}  // namespace

TEST(MasksCache, MadeOnceThenReusedAndReadAsMasks) {
  testing::TempDir dir;
  const Written w = write_clip(dir, 5);
  const BoxMasks first = ensure_box_masks(dir / "frames", dir / "cache", w.options);
  EXPECT_FALSE(first.from_cache);
  EXPECT_EQ(first.frames, 5);
  EXPECT_EQ(first.folder.rfind(fs::absolute(dir / "cache").lexically_normal().string() + "/masks-", 0), 0u)
      << first.folder;
  EXPECT_TRUE(is_s3o_folder(first.folder));
  const cv::Mat m4 = cv::imread(first.folder + "/00004.png", cv::IMREAD_GRAYSCALE);
  EXPECT_GT(testing::iou(m4, w.clip.masks[4]), 0.8);

  const BoxMasks second = ensure_box_masks(dir / "frames", dir / "cache", w.options);
  EXPECT_TRUE(second.from_cache);
  EXPECT_EQ(second.folder, first.folder);

  // The folder is the phases' --masks.
  PreprocessOptions p;
  p.footage.footage = dir / "frames";
  p.footage.masks = first.folder;
  p.footage.working_size = 0;
  p.cache_dir = dir / "cache";
  p.threads = 2;
  const Preprocessed pre = preprocess(p);
  EXPECT_EQ(pre.footage.num_frames(), 5);

  // Another box, or other footage, is another entry.
  SegmentationOptions other = w.options;
  other.box_x1 -= 1;
  EXPECT_NE(box_masks_entry(dir / "frames", dir / "cache", other), first.folder);
  cv::imwrite(dir / "frames/00002.png", w.clip.frames[3]);
  EXPECT_NE(box_masks_entry(dir / "frames", dir / "cache", w.options), first.folder);
}

TEST(MasksCache, DamagedEntryIsMadeAgain) {
  testing::TempDir dir;
  const Written w = write_clip(dir, 3);
  const BoxMasks first = ensure_box_masks(dir / "frames", dir / "cache", w.options);
  fs::remove(first.folder + "/00001.png");
  EXPECT_FALSE(ensure_box_masks(dir / "frames", dir / "cache", w.options).from_cache);
  EXPECT_TRUE(is_regular_file(first.folder + "/00001.png"));
}

TEST(MasksCache, CancelledRunLeavesNoEntry) {
  testing::TempDir dir;
  const Written w = write_clip(dir, 5);
  auto token = std::make_shared<CancelToken>();
  int calls = 0;
  Progress progress([&](const std::string&, double, const std::string&) {
    if (++calls == 4) token->cancel();
  }, token);
  EXPECT_THROW(ensure_box_masks(dir / "frames", dir / "cache", w.options, progress), Cancelled);
  EXPECT_FALSE(fs::exists(box_masks_entry(dir / "frames", dir / "cache", w.options)));
}

TEST(MasksCache, BadBoxIsAnInputError) {
  testing::TempDir dir;
  Written w = write_clip(dir, 3);
  w.options.box_frame = 3;
  try {
    ensure_box_masks(dir / "frames", dir / "cache", w.options);
    ADD_FAILURE() << "no error for a box on frame 3 of 3";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ensure_box_masks(dir / "nothing", dir / "cache", w.options), InputError);
}

}  // namespace s3o
