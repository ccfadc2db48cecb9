// Segmentation on DAVIS footage (../shared/data): a box from the first frame's true mask,
// masks scored against the DAVIS masks. Only the first frames of one clip, to stay quick;
// the full figures are the segmentation section of scripts/bench.
#include <cmath>
#include <cstdint>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "s3o/core/files.h"
#include "s3o/segmentation/box_segmentation.h"
#include "s3o/segmentation/frames.h"
#include "s3o/segmentation/segmentation.h"
#include "s3o/segmentation/test_clips.h"

namespace s3o {

namespace {

// The first `frames` frames of a DAVIS clip at the working size, their true masks there
// (CV_8UC1 0/255) and the box, in original pixels, of the first frame's true mask.
struct DavisStart {
  FrameSequence seq;
  std::vector<cv::Mat> truth;
  cv::Rect box;
};

DavisStart davis_start(const std::string& clip, int frames) {
  DavisStart d;
  d.seq = read_frames(clip + "/frames", 480);
  d.seq.frames.resize(frames);
  const auto files = list_files(clip + "/masks");
  for (int t = 0; t < frames; ++t) {
    const cv::Mat m = cv::imread(files[t], cv::IMREAD_GRAYSCALE) > 0;
    if (t == 0) d.box = cv::boundingRect(m);
    cv::Mat small;
    cv::resize(m, small, d.seq.working_size, 0, 0, cv::INTER_AREA);
    d.truth.push_back(small > 127);
  }
  return d;
}

SegmentationOptions box_options(const cv::Rect& r) {
  SegmentationOptions o;
  o.box_x0 = r.x, o.box_y0 = r.y, o.box_x1 = r.x + r.width, o.box_y1 = r.y + r.height;
  return o;
}

}  // namespace

TEST(SegmentationDavis, DogFromTheFirstFramesBox) {
  const std::string clip = std::string(S3O_SHARED_DATA) + "/davis/dog";
  if (!is_directory(clip + "/frames")) GTEST_SKIP() << "no DAVIS data at " << clip;
  constexpr int kFrames = 12;
  const DavisStart d = davis_start(clip, kFrames);
  const auto masks = segment_video(d.seq.frames, d.seq.original_size, box_options(d.box));
  double sum = 0;
  for (int t = 0; t < kFrames; ++t) sum += testing::iou(masks[t], d.truth[t]);
  EXPECT_GT(sum / kFrames, 0.75);
  EXPECT_GT(testing::iou(masks[0], d.truth[0]), 0.8);
}

// libby's first frame: a post crosses the dog, and the box's segmentation takes in the
// post and the ground beside it and loses the tail (IoU 0.68). The round trip, 15 frames
// on, where the dog has walked clear of the post, and back, gives 0.85.
TEST(SegmentationDavis, LibbysMarkedFrameCheckedByARoundTrip) {
  const std::string clip = std::string(S3O_SHARED_DATA) + "/davis/libby";
  if (!is_directory(clip + "/frames")) GTEST_SKIP() << "no DAVIS data at " << clip;
  const DavisStart d = davis_start(clip, 16);
  SegmentationOptions o = box_options(d.box);
  o.round_trip = 0;
  const double plain = testing::iou(segment_video(d.seq.frames, d.seq.original_size, o)[0], d.truth[0]);
  o.round_trip = SegmentationOptions().round_trip;
  const double checked = testing::iou(segment_video(d.seq.frames, d.seq.original_size, o)[0], d.truth[0]);
  EXPECT_LT(plain, 0.75);
  EXPECT_GT(checked, 0.8);
}

// The marked frame of breakdance: k-means from seed 1 or 2 once settled on the dancer
// without his legs (IoU 0.49, against 0.74 from seed 0); the restarts, the one that
// moves most kept, give the whole dancer from every seed.
TEST(SegmentationDavis, BreakdanceMarkedFrameFromEverySeed) {
  const std::string clip = std::string(S3O_SHARED_DATA) + "/davis/breakdance";
  if (!is_directory(clip + "/frames")) GTEST_SKIP() << "no DAVIS data at " << clip;
  const DavisStart d = davis_start(clip, 2);
  const FrameSequence& seq = d.seq;
  const cv::Mat& truth = d.truth[0];
  const cv::Rect r = d.box;
  const double s = seq.scale;
  const cv::Rect box = cv::Rect(cv::Point(static_cast<int>(std::floor(r.x * s)), static_cast<int>(std::floor(r.y * s))),
                                cv::Point(static_cast<int>(std::ceil(r.br().x * s)), static_cast<int>(std::ceil(r.br().y * s)))) &
                       cv::Rect(0, 0, seq.working_size.width, seq.working_size.height);
  for (const uint64_t seed : {0, 1, 2}) {
    BoxSegmentationOptions o;
    o.seed = seed;
    EXPECT_GT(testing::iou(segment_box(seq.frames, 0, box, cv::Mat(), o), truth), 0.7) << "seed " << seed;
  }
}

}  // namespace s3o
