#include "s3o/segmentation/strokes.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "s3o/core/error.h"

namespace s3o {
namespace {

std::string error_of(const nlohmann::json& j) {
  try {
    strokes_from_json(j, "corrections.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(MaskStrokes, ReadFromJson) {
  const auto j = nlohmann::json::parse(R"([
    {"frame": 3, "points": [[10, 20], [30.5, 40]], "foreground": false, "radius": 8},
    {"frame": 0, "points": [[5, 6]]}
  ])");
  const std::vector<MaskStroke> s = strokes_from_json(j, "strokes");
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].frame, 3);
  ASSERT_EQ(s[0].points.size(), 2u);
  EXPECT_EQ(s[0].points[1], cv::Point2d(30.5, 40));
  EXPECT_FALSE(s[0].foreground);
  EXPECT_EQ(s[0].radius, 8);
  EXPECT_TRUE(s[1].foreground);  // the defaults
  EXPECT_EQ(s[1].radius, MaskStroke().radius);
  // An object with "strokes" is the same; and the JSON comes back as it was read.
  EXPECT_EQ(strokes_from_json({{"strokes", j}}, "strokes").size(), 2u);
  const auto again = strokes_from_json(strokes_to_json(s), "strokes");
  ASSERT_EQ(again.size(), 2u);
  EXPECT_EQ(again[0].points, s[0].points);
  EXPECT_EQ(again[0].foreground, s[0].foreground);
  EXPECT_EQ(again[0].radius, s[0].radius);
  EXPECT_TRUE(strokes_from_json(nlohmann::json::array(), "strokes").empty());
}

TEST(MaskStrokes, BadStrokesNameTheSourceAndTheStroke) {
  EXPECT_NE(error_of(nlohmann::json::parse(R"({"frame": 1})")).find("corrections.json"), std::string::npos);
  EXPECT_NE(error_of(nlohmann::json::parse("3")).find("must be a list"), std::string::npos);
  const std::string no_points = error_of(nlohmann::json::parse(R"([{"frame": 1, "points": [[1, 2]]}, {"frame": 1}])"));
  EXPECT_NE(no_points.find("stroke 2"), std::string::npos) << no_points;
  EXPECT_NE(no_points.find("points"), std::string::npos) << no_points;
  EXPECT_NE(error_of(nlohmann::json::parse(R"([{"points": [[1, 2]]}])")).find("\"frame\""), std::string::npos);
  EXPECT_NE(error_of(nlohmann::json::parse(R"([{"frame": 1.5, "points": [[1, 2]]}])")).find("\"frame\""),
            std::string::npos);
  EXPECT_NE(error_of(nlohmann::json::parse(R"([{"frame": 1, "points": [[1]]}])")).find("[x, y]"),
            std::string::npos);
  EXPECT_NE(error_of(nlohmann::json::parse(R"([{"frame": 1, "points": [["a", 2]]}])")).find("number"),
            std::string::npos);
  EXPECT_NE(error_of(nlohmann::json::parse(R"([{"frame": 1, "points": [[1, 2]], "foreground": "yes"}])"))
                .find("foreground"),
            std::string::npos);
  EXPECT_NE(error_of(nlohmann::json::parse(R"([{"frame": 1, "points": [[1, 2]], "radius": 0}])")).find("radius"),
            std::string::npos);
  EXPECT_NE(error_of(nlohmann::json::parse(R"([{"frame": 1, "points": [[1, 2]], "colour": 1}])")).find("colour"),
            std::string::npos);
}

TEST(MaskStrokes, ReadFromAFile) {
  const auto dir = std::filesystem::temp_directory_path() / "s3o_strokes_test";
  std::filesystem::create_directories(dir);
  const std::string good = (dir / "good.json").string(), bad = (dir / "bad.json").string();
  std::ofstream(good) << R"({"strokes": [{"frame": 2, "points": [[1, 2], [3, 4]]}]})";
  std::ofstream(bad) << "[{\"frame\": 2,";
  const auto s = read_strokes(good);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].frame, 2);
  try {
    read_strokes(bad);
    FAIL() << "a broken file must throw";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not JSON"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_strokes((dir / "missing.json").string()), InputError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace s3o
