// Files and folders: atomic folder output, the S3O marker, content hashes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace s3o {

// Writes a folder atomically: everything goes into a temporary sibling folder, and
// commit() renames it into place. Until commit() the destination is untouched; if the
// object is destroyed without commit() (an error, a cancel) the temporary folder is removed.
//
// The destination may be replaced only if it does not exist, is empty, or carries the S3O
// marker (a folder S3O wrote); otherwise the constructor throws InputError and nothing is
// written, so a user's folder is never clobbered.
class AtomicFolder {
 public:
  explicit AtomicFolder(const std::string& destination);
  ~AtomicFolder();
  AtomicFolder(const AtomicFolder&) = delete;
  AtomicFolder& operator=(const AtomicFolder&) = delete;

  // The temporary folder to write into.
  const std::string& path() const { return temp_; }
  // `name` inside the temporary folder.
  std::string file(const std::string& name) const { return temp_ + "/" + name; }
  // Writes the marker and renames the temporary folder onto the destination.
  void commit();

 private:
  std::string destination_, temp_;
  bool committed_ = false;
};

// True when `folder` was written by S3O (holds the marker file).
bool is_s3o_folder(const std::string& folder);

// The regular files in `folder`, sorted by name; InputError naming the folder when it is
// missing or not a folder.
std::vector<std::string> list_files(const std::string& folder);

bool is_directory(const std::string& path);
bool is_regular_file(const std::string& path);

// Lower-case extension without the dot ("jpg" for "a/B.JPG").
std::string extension(const std::string& path);

// 64-bit content hash (xxHash XXH3) of a file's bytes, as 16 hex digits; InputError naming
// the file when it cannot be read.
std::string hash_file(const std::string& path);
// XXH3 of a string, as 16 hex digits.
std::string hash_string(const std::string& text);

// Writes `text` to `path` through a temporary file renamed into place.
void write_text_atomic(const std::string& path, const std::string& text);
std::string read_text(const std::string& path);

}  // namespace s3o
