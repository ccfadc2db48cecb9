#include "s3o/segmentation/segmentation.h"

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/core/testing.h"
#include "s3o/footage/footage.h"
#include "s3o/segmentation/test_clips.h"

namespace s3o {
namespace {

// The box just holding the mask's pixels, in continuous pixels.
void box_around(const cv::Mat& mask, SegmentationOptions* o, int margin = 3) {
  const cv::Rect r = cv::boundingRect(mask);
  o->box_x0 = std::max(0, r.x - margin);
  o->box_y0 = std::max(0, r.y - margin);
  o->box_x1 = std::min(mask.cols, r.x + r.width + margin);
  o->box_y1 = std::min(mask.rows, r.y + r.height + margin);
}

SegmentationOptions options_for(const testing::SyntheticClip& clip, int frame = 0) {
  SegmentationOptions o;
  o.working_size = 0;
  box_around(clip.masks[frame], &o);
  o.box_frame = frame;
  return o;
}

double mean_iou(const std::vector<cv::Mat>& a, const std::vector<cv::Mat>& b) {
  EXPECT_EQ(a.size(), b.size());
  double sum = 0;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) sum += testing::iou(a[i], b[i]);
  return a.empty() ? 0 : sum / a.size();
}

// The message of the InputError `f` throws ("" when it throws none).
template <typename F>
std::string input_error(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Segmentation, SyntheticClipFromTheFirstFrame) {
  const auto clip = testing::moving_subject(12, cv::Size(240, 160));
  const SegmentationOptions o = options_for(clip);
  const auto masks = segment_video(clip.frames, clip.frames[0].size(), o);
  ASSERT_EQ(masks.size(), clip.frames.size());
  for (const auto& m : masks) {
    EXPECT_EQ(m.type(), CV_8UC1);
    EXPECT_EQ(m.size(), clip.frames[0].size());
  }
  EXPECT_GT(testing::iou(masks[0], clip.masks[0]), 0.9);
  EXPECT_GT(testing::iou(masks.back(), clip.masks.back()), 0.85);
  EXPECT_GT(mean_iou(masks, clip.masks), 0.88);
}

// A post across the subject on the marked frame splits it, and the box's segmentation
// keeps the larger piece: the tail's side is lost (libby's dog behind a post). Carried 15
// frames on, where the subject has passed the post, and back, the mask holds both sides,
// and its subject stands out more in motion from the rest of the box, so it is kept.
TEST(Segmentation, ARoundTripFindsThePartBeyondAPost) {
  const cv::Size size(240, 160);
  const auto clip = testing::behind_a_post(20, size, 4.0, 60, 6);
  SegmentationOptions o = options_for(clip);
  o.round_trip = 0;
  const auto plain = segment_video(clip.frames, size, o);
  EXPECT_LT(testing::iou(plain[0], clip.masks[0]), 0.8);
  o.round_trip = 15;
  const auto checked = segment_video(clip.frames, size, o);
  EXPECT_GT(testing::iou(checked[0], clip.masks[0]), 0.9);
  EXPECT_GT(mean_iou(checked, clip.masks), mean_iou(plain, clip.masks) + 0.02);
  // A mask that comes back overlapping the box's by less than round_trip_overlap is not
  // the same subject: the box's stays.
  o.round_trip_overlap = 0.95;
  const auto refused = segment_video(clip.frames, size, o);
  EXPECT_EQ(cv::countNonZero(refused[0] != plain[0]), 0);
  // Nor is one that stands out by less than round_trip_margin more than the box's: the
  // whole subject stands out here by far less than 100 units of the motion cue (whose
  // values are clamped to [-2, 4]), so the box's mask stays.
  o.round_trip_overlap = SegmentationOptions().round_trip_overlap;
  o.round_trip_margin = 100;
  const auto unmoved = segment_video(clip.frames, size, o);
  EXPECT_EQ(cv::countNonZero(unmoved[0] != plain[0]), 0);
}

// A still camera and a subject in the background's own colours, the motion cues off (as
// where the flow of fast dark legs fails): the colour models cannot tell subject from
// background, background subtraction can.
TEST(Segmentation, AStillCameraSubtractsTheBackground) {
  const cv::Size size(320, 160);
  const auto clip = testing::moving_subject(24, size, 3.0, -1, -2, /*pan=*/0, /*camouflage=*/true);
  SegmentationOptions o = options_for(clip);
  o.motion_weight = o.box_motion_weight = 0;
  o.background_weight = o.box_background_weight = 0;
  const double without = mean_iou(segment_video(clip.frames, size, o), clip.masks);
  o.background_weight = SegmentationOptions().background_weight;
  o.box_background_weight = SegmentationOptions().box_background_weight;
  const double with = mean_iou(segment_video(clip.frames, size, o), clip.masks);
  EXPECT_GT(with, 0.85);
  EXPECT_GT(with, without + 0.05);
}

// A subject that shows more of itself as it goes (it grows by half), in the background's
// colours: propagation from the first frame lags behind its growth, but shrinks the mask
// of the last frame well. The second pass, from the last frame segmented afresh, gives the
// later frames back.
TEST(Segmentation, ASecondPassFromTheFarEndFollowsASubjectThatGrows) {
  const cv::Size size(240, 160);
  const auto clip = testing::moving_subject(16, size, 1.0, -1, -2, 1, /*camouflage=*/true, /*grow=*/0.5);
  SegmentationOptions o = options_for(clip);
  o.second_pass = false;
  const auto one = segment_video(clip.frames, size, o);
  o.second_pass = true;
  const auto two = segment_video(clip.frames, size, o);
  EXPECT_LT(testing::iou(one.back(), clip.masks.back()), 0.9);
  EXPECT_GT(testing::iou(two.back(), clip.masks.back()), 0.95);
  EXPECT_GT(mean_iou(two, clip.masks), mean_iou(one, clip.masks) + 0.03);
  // The marked frame's mask is the first pass's.
  EXPECT_EQ(cv::countNonZero(two[0] != one[0]), 0);
  // Masks that overlap by less than second_pass_overlap are not the same subject: with
  // an overlap of 1 no frame takes the second pass's.
  o.second_pass_overlap = 1;
  const auto strict = segment_video(clip.frames, size, o);
  for (size_t t = 0; t < one.size(); ++t) EXPECT_EQ(cv::countNonZero(strict[t] != one[t]), 0) << "frame " << t;
}

TEST(Segmentation, BoxOnAMiddleFrameGoesBothWays) {
  const auto clip = testing::moving_subject(11, cv::Size(240, 160));
  const SegmentationOptions o = options_for(clip, 5);
  const auto masks = segment_video(clip.frames, clip.frames[0].size(), o);
  EXPECT_GT(testing::iou(masks.front(), clip.masks.front()), 0.85);
  EXPECT_GT(testing::iou(masks.back(), clip.masks.back()), 0.85);
  EXPECT_GT(mean_iou(masks, clip.masks), 0.88);
}

TEST(Segmentation, BoxInOriginalPixelsOfLargerFootage) {
  // Working frames at half the original size: the box is given in original pixels.
  const auto clip = testing::moving_subject(6, cv::Size(240, 160));
  SegmentationOptions o = options_for(clip);
  o.box_x0 *= 2, o.box_y0 *= 2, o.box_x1 *= 2, o.box_y1 *= 2;
  const auto masks = segment_video(clip.frames, cv::Size(480, 320), o);
  EXPECT_GT(mean_iou(masks, clip.masks), 0.85);
}

TEST(Segmentation, PropagatesAGivenKeyMask) {
  const auto clip = testing::moving_subject(8, cv::Size(240, 160));
  SegmentationOptions o;
  o.working_size = 0;
  const auto masks = propagate_masks(clip.frames, clip.frames[0].size(), 3, clip.masks[3], o);
  EXPECT_EQ(cv::norm(masks[3], clip.masks[3], cv::NORM_INF), 0);
  EXPECT_GT(mean_iou(masks, clip.masks), 0.9);
}

TEST(Segmentation, SameInputSameMasks) {
  const auto clip = testing::moving_subject(6, cv::Size(200, 140));
  const SegmentationOptions o = options_for(clip);
  const auto a = segment_video(clip.frames, clip.frames[0].size(), o);
  const auto b = segment_video(clip.frames, clip.frames[0].size(), o);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(cv::norm(a[i], b[i], cv::NORM_INF), 0) << i;
}

TEST(Segmentation, StrokesAreObeyed) {
  const auto clip = testing::moving_subject(4, cv::Size(200, 140));
  SegmentationOptions o = options_for(clip);
  // A background stroke across the subject on frame 2, a foreground one off it on frame 3.
  const cv::Rect r = cv::boundingRect(clip.masks[2]);
  MaskStroke cut;
  cut.frame = 2;
  cut.foreground = false;
  cut.radius = 3;
  cut.points = {{r.x + r.width * 0.5, r.y + 0.0}, {r.x + r.width * 0.5, r.y + r.height - 1.0}};
  MaskStroke add;
  add.frame = 3;
  add.radius = 4;
  add.points = {{8, 130}};
  o.strokes = {cut, add};
  const auto masks = segment_video(clip.frames, clip.frames[0].size(), o);
  const int cx = static_cast<int>(r.x + r.width * 0.5);
  for (int y = r.y; y < r.y + r.height; ++y) EXPECT_EQ(masks[2].at<uchar>(y, cx), 0) << y;
  EXPECT_EQ(masks[3].at<uchar>(130, 8), 255);
}

TEST(Segmentation, BoxThatCoversNothing) {
  const auto clip = testing::moving_subject(3, cv::Size(160, 120));
  SegmentationOptions o = options_for(clip);
  o.box_x1 = o.box_x0;  // zero width
  const std::string zero = input_error([&] { segment_video(clip.frames, clip.frames[0].size(), o); });
  EXPECT_NE(zero.find("covers nothing"), std::string::npos) << zero;
  o = options_for(clip);
  std::swap(o.box_y0, o.box_y1);  // upside down
  const std::string inverted = input_error([&] { o.Check(); });
  EXPECT_NE(inverted.find("covers nothing"), std::string::npos) << inverted;
  EXPECT_NE(inverted.find("--box"), std::string::npos) << inverted;
}

TEST(Segmentation, BoxOutsideTheFrame) {
  const auto clip = testing::moving_subject(3, cv::Size(160, 120));
  SegmentationOptions o = options_for(clip);
  o.box_x1 = 400;
  const std::string right = input_error([&] { segment_video(clip.frames, clip.frames[0].size(), o); });
  EXPECT_NE(right.find("outside the 160x120 frame"), std::string::npos) << right;
  o = options_for(clip);
  o.box_y0 = -5;
  EXPECT_NE(input_error([&] { segment_video(clip.frames, clip.frames[0].size(), o); }).find("outside"),
            std::string::npos);
}

TEST(Segmentation, BoxOnAFrameThatDoesNotExist) {
  const auto clip = testing::moving_subject(3, cv::Size(160, 120));
  SegmentationOptions o = options_for(clip);
  o.box_frame = 7;
  const std::string late = input_error([&] { segment_video(clip.frames, clip.frames[0].size(), o); });
  EXPECT_NE(late.find("frame 7"), std::string::npos) << late;
  EXPECT_NE(late.find("3 frames (0 to 2)"), std::string::npos) << late;
  o.box_frame = -1;
  EXPECT_NE(input_error([&] { o.Check(); }).find("--box-frame"), std::string::npos);
  o.box_frame = 0;
  MaskStroke s;
  s.frame = 9;
  s.points = {{5, 5}};
  o.strokes = {s};
  EXPECT_NE(input_error([&] { segment_video(clip.frames, clip.frames[0].size(), o); }).find("stroke 1 is on frame 9"),
            std::string::npos);
}

TEST(Segmentation, BadSettingsAreNamed) {
  // Each bad setting, and the words of the error that names it.
  using Spoil = std::function<void(SegmentationOptions&)>;
  const std::vector<std::pair<Spoil, std::string>> cases = {
      {[](SegmentationOptions& o) { o.method = "magic"; }, "method 'magic'"},
      {[](SegmentationOptions& o) { o.max_area_change = -1; }, "area change"},
      {[](SegmentationOptions& o) { o.box_background_bands = -1; }, "background bands"},
      {[](SegmentationOptions& o) { o.box_restarts = 0; }, "box restarts"},
      {[](SegmentationOptions& o) { o.window_anchor = 1; }, "window anchor"},
      {[](SegmentationOptions& o) { o.round_trip = -1; }, "round trip must be"},
      {[](SegmentationOptions& o) { o.round_trip_overlap = 1.5; }, "round trip's least overlap"},
      {[](SegmentationOptions& o) { o.round_trip_margin = -0.1; }, "round trip's margin"},
      {[](SegmentationOptions& o) { o.background_weight = -1; }, "background subtraction weight"},
      {[](SegmentationOptions& o) { o.second_pass_grow = -0.1; }, "second pass's growth"},
      {[](SegmentationOptions& o) { o.second_pass_margin = -1; }, "second pass's margin"},
  };
  for (const auto& [spoil, words] : cases) {
    SegmentationOptions o;
    o.box_x1 = o.box_y1 = 10;
    spoil(o);
    EXPECT_NE(input_error([&] { o.Check(); }).find(words), std::string::npos) << words;
  }
}

TEST(Segmentation, ReportsProgressAndCancels) {
  const auto clip = testing::moving_subject(6, cv::Size(160, 120));
  const SegmentationOptions o = options_for(clip);
  std::vector<double> fractions;
  std::vector<std::string> phases;
  Progress progress([&](const std::string& p, double f, const std::string&) {
    phases.push_back(p);
    fractions.push_back(f);
  }, std::make_shared<CancelToken>());
  segment_video(clip.frames, clip.frames[0].size(), o, progress);
  ASSERT_GE(fractions.size(), clip.frames.size());
  // Without a second pass, or with one that finds nothing to take, progress still ends at 1.
  for (const bool second : {false, true}) {
    SegmentationOptions p = o;
    p.second_pass = second;
    p.second_pass_overlap = 1;
    std::vector<double> f;
    segment_video(clip.frames, clip.frames[0].size(), p,
                  Progress([&](const std::string&, double x, const std::string&) { f.push_back(x); },
                           std::make_shared<CancelToken>()));
    ASSERT_FALSE(f.empty());
    EXPECT_DOUBLE_EQ(f.back(), 1.0) << "second pass " << second;
  }
  for (const auto& p : phases) EXPECT_EQ(p, "masks");
  EXPECT_DOUBLE_EQ(fractions.back(), 1.0);
  for (size_t i = 1; i < fractions.size(); ++i) EXPECT_GE(fractions[i], fractions[i - 1] - 1e-9);

  auto token = std::make_shared<CancelToken>();
  int calls = 0;
  Progress cancelling([&](const std::string&, double, const std::string&) {
    if (++calls == 3) token->cancel();
  }, token);
  EXPECT_THROW(segment_video(clip.frames, clip.frames[0].size(), o, cancelling), Cancelled);
}

TEST(Segmentation, MaskFolderFromFootageServesAsMasks) {
  testing::TempDir dir;
  const auto clip = testing::moving_subject(5, cv::Size(200, 140));
  std::filesystem::create_directories(dir / "frames");
  for (size_t i = 0; i < clip.frames.size(); ++i)
    cv::imwrite(dir / ("frames/" + std::to_string(10000 + i).substr(1) + ".png"), clip.frames[i]);
  SegmentationOptions o = options_for(clip);
  o.working_size = 100;  // half size: masks come back at the original size
  const MaskResult r = make_masks(dir / "frames", o);
  ASSERT_EQ(r.masks.size(), 5u);
  EXPECT_EQ(r.masks[0].size(), cv::Size(200, 140));
  EXPECT_EQ(r.working_masks[0].size(), cv::Size(100, 70));
  EXPECT_GT(testing::iou(r.masks[4], clip.masks[4]), 0.8);
  write_mask_folder(dir / "masks", r.masks, "{}");
  EXPECT_TRUE(is_s3o_folder(dir / "masks"));
  EXPECT_TRUE(is_regular_file(dir / "masks/00004.png"));
  // load_footage takes the folder as --masks (the record is a hidden file it skips).
  FootageOptions f;
  f.footage = dir / "frames";
  f.masks = dir / "masks";
  f.working_size = 0;
  const Footage footage = load_footage(f);
  EXPECT_EQ(footage.num_frames(), 5);
  // A folder S3O did not write is never replaced.
  std::filesystem::create_directories(dir / "mine");
  std::ofstream(dir / "mine/notes.txt") << "mine";
  EXPECT_THROW(write_mask_folder(dir / "mine", r.masks), InputError);
  EXPECT_TRUE(is_regular_file(dir / "mine/notes.txt"));
}

TEST(Segmentation, FingerprintFollowsTheSettings) {
  SegmentationOptions a;
  a.box_x1 = a.box_y1 = 10;
  EXPECT_EQ(segmentation_fingerprint(a), segmentation_fingerprint(SegmentationOptions(a)));
  // Each setting changed alone changes the fingerprint.
  using Change = std::function<void(SegmentationOptions&)>;
  const std::vector<std::pair<Change, std::string>> changes = {
      {[](SegmentationOptions& o) { o.box_frame = 1; }, "box_frame"},
      {[](SegmentationOptions& o) { o.smoothness = 3; }, "smoothness"},
      {[](SegmentationOptions& o) { o.box_background_bands = 0; }, "box_background_bands"},
      {[](SegmentationOptions& o) { o.window_anchor = 0; }, "window_anchor"},
      {[](SegmentationOptions& o) { o.box_restarts = 1; }, "box_restarts"},
      {[](SegmentationOptions& o) { o.background_weight = 0; }, "background_weight"},
      {[](SegmentationOptions& o) { o.box_background_weight = 0; }, "box_background_weight"},
      {[](SegmentationOptions& o) { o.second_pass = false; }, "second_pass"},
      {[](SegmentationOptions& o) { o.second_pass_margin = 0.3; }, "second_pass_margin"},
      {[](SegmentationOptions& o) { o.round_trip = 0; }, "round_trip"},
      {[](SegmentationOptions& o) { o.round_trip_overlap = 0.7; }, "round_trip_overlap"},
      {[](SegmentationOptions& o) { o.round_trip_margin = 0.2; }, "round_trip_margin"},
  };
  for (const auto& [change, name] : changes) {
    SegmentationOptions b = a;
    change(b);
    EXPECT_NE(segmentation_fingerprint(a), segmentation_fingerprint(b)) << name;
  }
}

}  // namespace s3o
