#include "s3o/core/npy.h"

#include <fstream>

#include <gtest/gtest.h>

#include "s3o/core/error.h"
#include "s3o/core/testing.h"

namespace s3o {

TEST(Npy, RoundTripsShapesAndTypes) {
  testing::TempDir dir;
  const float values[6] = {1, 2, 3, 4, 5, -6.5f};
  write_npy<float>(dir / "a.npy", values, {2, 3});
  NpyArray a = read_npy(dir / "a.npy", "<f4", 2);
  EXPECT_EQ(a.shape, (std::vector<int64_t>{2, 3}));
  EXPECT_FLOAT_EQ(a.as<float>()[5], -6.5f);

  const int32_t ints[3] = {7, 8, 9};
  write_npy<int32_t>(dir / "b.npy", ints, {3});
  NpyArray b = read_npy(dir / "b.npy");
  EXPECT_EQ(b.dtype, "<i4");
  EXPECT_EQ(b.shape, (std::vector<int64_t>{3}));
  EXPECT_EQ(b.as<int32_t>()[2], 9);
}

TEST(Npy, HeaderIsAlignedVersionOne) {
  testing::TempDir dir;
  const uint8_t v[4] = {1, 2, 3, 4};
  write_npy<uint8_t>(dir / "c.npy", v, {1, 2, 2});
  std::ifstream in(dir / "c.npy", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(bytes.substr(1, 5), "NUMPY");
  EXPECT_EQ(bytes[6], 1);
  EXPECT_EQ(bytes[7], 0);
  EXPECT_EQ((bytes.size() - 4) % 64, 0u);  // header padded to 64, 4 bytes of data
  EXPECT_NE(bytes.find("'shape': (1, 2, 2)"), std::string::npos);
}

TEST(Npy, BadFilesGiveInputErrorsNamingTheFile) {
  testing::TempDir dir;
  EXPECT_THROW(read_npy(dir / "missing.npy"), InputError);
  { std::ofstream(dir / "text.npy") << "hello"; }
  try {
    read_npy(dir / "text.npy");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("text.npy"), std::string::npos);
  }
  const float values[4] = {1, 2, 3, 4};
  write_npy<float>(dir / "t.npy", values, {4});
  std::filesystem::resize_file(dir / "t.npy", std::filesystem::file_size(dir / "t.npy") - 4);
  EXPECT_THROW(read_npy(dir / "t.npy"), InputError);
  EXPECT_THROW(read_npy(dir / "t.npy", "<i4", 1), InputError);
}

}  // namespace s3o
