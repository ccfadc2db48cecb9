#include "s3o/footage/footage.h"

#include <filesystem>
#include <fstream>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "s3o/core/error.h"
#include "s3o/core/testing.h"

namespace fs = std::filesystem;

namespace s3o {
namespace {

// The working size exactly as given: the test discs are small enough to raise it otherwise.
FootageOptions clip_options(const testing::TempDir& dir, int working_size = 0) {
  FootageOptions o;
  o.footage = dir / "clip/frames";
  o.masks = dir / "clip/masks";
  o.working_size = working_size;
  o.subject_size = 0;
  return o;
}

// Expects InputError whose message contains `needle`.
template <typename F>
void expect_input_error(F&& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one mentioning '" << needle << "'";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(Footage, ReadsAFrameFolderAtTheWorkingResolution) {
  testing::TempDir dir;
  testing::write_moving_disc(dir / "clip", 5, cv::Size(320, 180));
  FootageOptions o = clip_options(dir, 160);
  o.fps = 25;
  Footage f = load_footage(o);
  ASSERT_EQ(f.num_frames(), 5);
  EXPECT_EQ(f.original_size, cv::Size(320, 180));
  EXPECT_EQ(f.working_size, cv::Size(160, 90));
  EXPECT_DOUBLE_EQ(f.scale, 0.5);
  EXPECT_EQ(*f.fps, 25);
  EXPECT_EQ(f.frame_names[0], "00000.png");
  EXPECT_EQ(f.frames[0].type(), CV_8UC3);
  EXPECT_EQ(f.masks[0].size(), f.working_size);
  // The disc of radius 45 centred at (106, 90) original, so (53, 45) working, radius 22.5.
  const cv::Rect b = f.bboxes[0];
  EXPECT_NEAR(b.x + b.width / 2.0, 53.3, 1.5);
  EXPECT_NEAR(b.width, 45, 2);
  EXPECT_NEAR(cv::countNonZero(f.masks[0]), M_PI * 22.5 * 22.5, 60);
}

TEST(Footage, NeverUpscalesAndKeepsTheOriginalWhenAsked) {
  testing::TempDir dir;
  testing::write_moving_disc(dir / "clip", 2, cv::Size(200, 100));
  EXPECT_EQ(load_footage(clip_options(dir, 480)).working_size, cv::Size(200, 100));
  EXPECT_EQ(load_footage(clip_options(dir, 0)).scale, 1.0);
}

TEST(Footage, ASmallSubjectRaisesTheWorkingScaleUpToTheOriginal) {
  FootageOptions o;
  o.working_size = 480;
  o.subject_size = 55;
  const cv::Size frame(960, 540);  // 480 is half the original
  // A subject 200 pixels across in every frame is 100 at half size: the scale stays 0.5.
  EXPECT_DOUBLE_EQ(working_scale(frame, std::vector<double>(20, 200.0), o), 0.5);
  // 80 pixels across is 40 at half size: the scale rises to 55 / 80.
  EXPECT_DOUBLE_EQ(working_scale(frame, std::vector<double>(20, 80.0), o), 55.0 / 80);
  // The size that counts is that of the smaller frames, one in ten: a clip whose subject is
  // 200 across but 80 in 2 of its 20 frames rises, and one that is 80 in 1 frame does not.
  std::vector<double> sizes(20, 200.0);
  sizes[3] = 80;
  EXPECT_DOUBLE_EQ(working_scale(frame, sizes, o), 0.5);
  sizes[11] = 80;
  EXPECT_DOUBLE_EQ(working_scale(frame, sizes, o), 55.0 / 80);
  // Never above the original size; frames of no subject do not count; 0 turns the rise off.
  EXPECT_DOUBLE_EQ(working_scale(frame, std::vector<double>(20, 30.0), o), 1.0);
  EXPECT_DOUBLE_EQ(working_scale(frame, {0, 0, 0, 200, 200}, o), 0.5);
  o.subject_size = 0;
  EXPECT_DOUBLE_EQ(working_scale(frame, std::vector<double>(20, 30.0), o), 0.5);
  o.working_size = 0;
  EXPECT_DOUBLE_EQ(working_scale(frame, std::vector<double>(20, 30.0), o), 1.0);
  // The smaller frames' size is the tenth percentile, frames of no subject left out.
  std::vector<double> ramp;
  for (int i = 1; i <= 21; ++i) ramp.push_back(i);
  EXPECT_DOUBLE_EQ(smaller_frames_size(ramp), 3.0);
  ramp.insert(ramp.begin(), 5, 0.0);
  EXPECT_DOUBLE_EQ(smaller_frames_size(ramp), 3.0);
  EXPECT_DOUBLE_EQ(smaller_frames_size({0, 0}), 0.0);
}

TEST(Footage, ReadsASmallSubjectAtAHigherResolution) {
  testing::TempDir dir;
  // A disc of radius 45 is 45 sqrt(pi) = 79.8 pixels across in a 320x180 frame, so 39.9 at
  // the working size 160 asked for: a subject size of 60 raises that to 320 * 60 / 79.8.
  testing::write_moving_disc(dir / "clip", 5, cv::Size(320, 180));
  FootageOptions o = clip_options(dir, 160);
  o.subject_size = 60;
  std::vector<testing::Report> reports;
  Footage f = load_footage(o, testing::recording(&reports));
  EXPECT_NEAR(f.working_size.width, 320 * 60 / (45 * std::sqrt(M_PI)), 1.0);
  // The last report says the resolution was raised, and why.
  ASSERT_FALSE(reports.empty());
  const std::string& said = reports.back().message;
  EXPECT_NE(said.find("raised from 160 as the subject is under 60 pixels across"), std::string::npos) << said;
  EXPECT_DOUBLE_EQ(f.scale, static_cast<double>(f.working_size.width) / 320);
  EXPECT_EQ(f.masks[0].size(), f.working_size);
  EXPECT_NEAR(std::sqrt(cv::countNonZero(f.masks[0])), 60, 1.5);
}

TEST(Footage, ReadsAVideoAndItsFrameRate) {
  testing::TempDir dir;
  testing::write_moving_disc(dir / "clip", 6, cv::Size(160, 96));
  cv::VideoWriter writer(dir / "clip.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 12.0,
                         cv::Size(160, 96));
  ASSERT_TRUE(writer.isOpened());
  for (int t = 0; t < 6; ++t) {
    char name[32];
    std::snprintf(name, sizeof name, "/%05d.png", t);
    writer.write(cv::imread(dir / "clip/frames" + std::string(name)));
  }
  writer.release();
  FootageOptions o = clip_options(dir);
  o.footage = dir / "clip.avi";
  Footage f = load_footage(o);
  EXPECT_EQ(f.num_frames(), 6);
  ASSERT_TRUE(f.fps.has_value());
  EXPECT_NEAR(*f.fps, 12.0, 1e-6);
  EXPECT_EQ(f.frame_names[3], "00003");
}

TEST(Footage, MasksCountAnyLabelAsForeground) {
  testing::TempDir dir;
  testing::write_moving_disc(dir / "clip", 2, cv::Size(100, 60));
  // A label image as a DAVIS palette PNG decodes to: labels 1 and 2, background 0.
  cv::Mat labels = cv::Mat::zeros(60, 100, CV_8UC1);
  cv::rectangle(labels, cv::Rect(10, 10, 30, 30), 1, cv::FILLED);
  cv::rectangle(labels, cv::Rect(40, 10, 30, 30), 2, cv::FILLED);
  cv::imwrite(dir / "clip/masks/00000.png", labels);
  Footage f = load_footage(clip_options(dir));
  EXPECT_EQ(cv::countNonZero(f.masks[0]), 60 * 30);
}

TEST(Footage, CleanMaskKeepsTheLargestComponentAndFillsHoles) {
  cv::Mat m = cv::Mat::zeros(50, 50, CV_8UC1);
  cv::rectangle(m, cv::Rect(0, 0, 30, 30), 255, cv::FILLED);  // touches the border
  cv::rectangle(m, cv::Rect(10, 10, 5, 5), 0, cv::FILLED);    // a hole
  cv::rectangle(m, cv::Rect(40, 40, 3, 3), 255, cv::FILLED);  // a speck
  clean_mask(m);
  EXPECT_EQ(cv::countNonZero(m), 900);
  EXPECT_EQ(m.at<uchar>(12, 12), 255);
  EXPECT_EQ(m.at<uchar>(41, 41), 0);
}

TEST(Footage, CleanMaskKeepsThePiecesAnOccluderCutsOffButNotSpecks) {
  // A body of 60x30 cut in two by a post 4 pixels wide, and a speck.
  cv::Mat m = cv::Mat::zeros(80, 120, CV_8UC1);
  cv::rectangle(m, cv::Rect(10, 10, 60, 30), 255, cv::FILLED);
  cv::rectangle(m, cv::Rect(45, 0, 4, 80), 0, cv::FILLED);
  cv::rectangle(m, cv::Rect(110, 70, 3, 3), 255, cv::FILLED);
  clean_mask(m);
  EXPECT_EQ(cv::countNonZero(m), 56 * 30);
  EXPECT_EQ(m.at<uchar>(20, 60), 255);  // the smaller piece, right of the post
  EXPECT_EQ(m.at<uchar>(20, 46), 0);    // the post stays background
  EXPECT_EQ(m.at<uchar>(71, 111), 0);   // the speck is dropped
}

TEST(Footage, BadInputsGiveOneClearSentence) {
  testing::TempDir dir;
  testing::write_moving_disc(dir / "clip", 4, cv::Size(80, 48));
  FootageOptions o = clip_options(dir);

  // A missing file.
  FootageOptions missing = o;
  missing.footage = dir / "nothing.mp4";
  expect_input_error([&] { load_footage(missing); }, "nothing.mp4");

  // A file that is not a video.
  std::ofstream(dir / "notes.mp4") << "this is not a video";
  FootageOptions text = o;
  text.footage = dir / "notes.mp4";
  expect_input_error([&] { load_footage(text); }, "notes.mp4");

  // A video with no frames.
  {
    cv::VideoWriter w(dir / "empty.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10,
                      cv::Size(80, 48));
  }
  FootageOptions empty_video = o;
  empty_video.footage = dir / "empty.avi";
  expect_input_error([&] { load_footage(empty_video); }, "empty.avi");

  // Fewer masks than frames, then more.
  fs::rename(dir / "clip/masks/00003.png", dir / "spare.png");
  expect_input_error([&] { load_footage(o); }, "3 masks");
  fs::copy(dir / "spare.png", dir / "clip/masks/00003.png");
  fs::copy(dir / "spare.png", dir / "clip/masks/00004.png");
  expect_input_error([&] { load_footage(o); }, "5 masks");
  fs::remove(dir / "clip/masks/00004.png");

  // A mask of another size.
  cv::imwrite(dir / "clip/masks/00002.png", cv::Mat::ones(40, 40, CV_8UC1) * 255);
  expect_input_error([&] { load_footage(o); }, "00002.png is 40x40");

  // An empty mask in some frame names the frame.
  cv::imwrite(dir / "clip/masks/00002.png", cv::Mat::zeros(48, 80, CV_8UC1));
  expect_input_error([&] { load_footage(o); }, "frame 2");

  // A mask folder with files that are not images.
  fs::copy(dir / "spare.png", dir / "clip/masks/00002.png", fs::copy_options::overwrite_existing);
  std::ofstream(dir / "clip/masks/readme.txt") << "hello";
  expect_input_error([&] { load_footage(o); }, "readme.txt");
  fs::remove(dir / "clip/masks/readme.txt");
  EXPECT_NO_THROW(load_footage(o));

  // Settings.
  FootageOptions bad = o;
  bad.working_size = 10;
  expect_input_error([&] { load_footage(bad); }, "working size");
  bad = o;
  bad.subject_size = -1;
  expect_input_error([&] { load_footage(bad); }, "subject size");
}

TEST(Footage, FingerprintFollowsContentNotTime) {
  testing::TempDir dir;
  testing::write_moving_disc(dir / "clip", 3, cv::Size(80, 48));
  FootageOptions o = clip_options(dir);
  const std::string a = footage_fingerprint(o);
  fs::last_write_time(dir / "clip/masks/00001.png", fs::file_time_type::clock::now());
  EXPECT_EQ(a, footage_fingerprint(o));
  cv::imwrite(dir / "clip/masks/00001.png", cv::Mat::ones(48, 80, CV_8UC1) * 255);
  EXPECT_NE(a, footage_fingerprint(o));
  // The footage alone, as the cache of masks made from a box keys it.
  EXPECT_NE(files_fingerprint(o.footage).find("00002.png:"), std::string::npos);
  EXPECT_EQ(files_fingerprint(o.footage), files_fingerprint(o.footage));
  expect_input_error([&] { files_fingerprint(dir / "nothing"); }, "nothing does not exist");
}

}  // namespace s3o
