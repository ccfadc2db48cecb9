#include "s3o/core/files.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "s3o/core/error.h"
#include "s3o/core/testing.h"

namespace fs = std::filesystem;

namespace s3o {

TEST(AtomicFolder, NothingAppearsUntilCommit) {
  testing::TempDir dir;
  const std::string out = dir / "result";
  {
    AtomicFolder folder(out);
    std::ofstream(folder.file("a.txt")) << "a";
    EXPECT_FALSE(fs::exists(out));
  }  // destroyed without commit: an error or a cancel
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 0);
  {
    AtomicFolder folder(out);
    std::ofstream(folder.file("a.txt")) << "first";
    folder.commit();
  }
  EXPECT_TRUE(is_s3o_folder(out));
  EXPECT_EQ(read_text(out + "/a.txt"), "first");
  {
    AtomicFolder folder(out);  // replaces a folder S3O wrote
    std::ofstream(folder.file("b.txt")) << "second";
    folder.commit();
  }
  EXPECT_FALSE(fs::exists(out + "/a.txt"));
  EXPECT_EQ(read_text(out + "/b.txt"), "second");
}

TEST(AtomicFolder, NeverReplacesAUsersFolder) {
  testing::TempDir dir;
  const std::string out = dir / "mine";
  fs::create_directories(out);
  std::ofstream(out + "/notes.txt") << "precious";
  EXPECT_THROW(AtomicFolder folder(out), InputError);
  EXPECT_EQ(read_text(out + "/notes.txt"), "precious");
  std::ofstream(dir / "file") << "x";
  EXPECT_THROW(AtomicFolder folder(dir / "file"), InputError);
}

TEST(AtomicFolder, UnwritableParentIsAnInputError) {
  testing::TempDir dir;
  if (::geteuid() != 0) {
    fs::create_directories(dir / "locked");
    fs::permissions(dir / "locked", fs::perms::owner_read | fs::perms::owner_exec);
    EXPECT_THROW(AtomicFolder folder(dir / "locked/out"), InputError);
    fs::permissions(dir / "locked", fs::perms::owner_all);
  }
  // Root may write anywhere permissions allow, but not into /proc or under a file.
  EXPECT_THROW(AtomicFolder folder("/proc/s3o-test-out"), InputError);
  std::ofstream(dir / "plain") << "x";
  EXPECT_THROW(AtomicFolder folder(dir / "plain/out"), InputError);
}

TEST(Files, HashesContentAndListsSorted) {
  testing::TempDir dir;
  std::ofstream(dir / "b.txt") << "same";
  std::ofstream(dir / "a.txt") << "same";
  std::ofstream(dir / ".hidden") << "x";
  EXPECT_EQ(hash_file(dir / "a.txt"), hash_file(dir / "b.txt"));
  EXPECT_EQ(hash_file(dir / "a.txt").size(), 16u);
  EXPECT_NE(hash_string("a"), hash_string("b"));
  auto files = list_files(dir.path());
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(fs::path(files[0]).filename(), "a.txt");
  EXPECT_EQ(extension("x/Y.JPG"), "jpg");
  EXPECT_THROW(list_files(dir / "nope"), InputError);
}

}  // namespace s3o
