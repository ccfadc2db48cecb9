#include "s3o/core/files.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <xxhash.h>

#include "s3o/core/error.h"

namespace fs = std::filesystem;

namespace s3o {

static const char kMarker[] = ".s3o";

static std::string hex64(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

static std::string unique_suffix() {
  // pid + a counter make concurrent writers in one process and across processes distinct.
  static std::atomic<unsigned> counter{0};
  return std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

bool is_directory(const std::string& path) {
  std::error_code ec;
  return fs::is_directory(path, ec);
}

bool is_regular_file(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

bool is_s3o_folder(const std::string& folder) {
  return is_regular_file(folder + "/" + kMarker);
}

AtomicFolder::AtomicFolder(const std::string& destination) {
  if (destination.empty()) throw InputError("no output folder was given (--out)");
  fs::path dest = fs::absolute(fs::path(destination)).lexically_normal();
  if (dest.filename().empty()) dest = dest.parent_path();
  destination_ = dest.string();
  std::error_code ec;
  if (fs::exists(dest, ec)) {
    if (!fs::is_directory(dest, ec))
      throw InputError("the output " + destination_ + " exists and is not a folder");
    if (!fs::is_empty(dest, ec) && !is_s3o_folder(destination_))
      throw InputError("the output folder " + destination_ +
                       " already holds files that S3O did not write; choose another folder");
  }
  fs::path parent = dest.parent_path();
  fs::create_directories(parent, ec);
  if (ec || !fs::is_directory(parent))
    throw InputError("cannot create the output folder " + destination_ + ": " +
                     (ec ? ec.message() : "its parent is not a folder"));
  if (::access(parent.c_str(), W_OK) != 0)
    throw InputError("the output folder " + destination_ + " cannot be written: " + parent.string() +
                     " is not writable");
  temp_ = (parent / ("." + dest.filename().string() + ".partial-" + unique_suffix())).string();
  fs::create_directories(temp_, ec);
  if (ec)
    throw InputError("the output folder " + destination_ + " cannot be written: " + ec.message());
}

AtomicFolder::~AtomicFolder() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(temp_, ec);
  }
}

void AtomicFolder::commit() {
  {
    std::ofstream marker(file(kMarker));
    marker << "written by S3O " << S3O_VERSION << "\n";
  }
  std::error_code ec;
  fs::path dest(destination_);
  fs::path old;
  if (fs::exists(dest, ec)) {
    // POSIX rename cannot replace a non-empty folder: move the old one aside first.
    old = dest.parent_path() / ("." + dest.filename().string() + ".old-" + unique_suffix());
    fs::rename(dest, old, ec);
    if (ec) throw Error("cannot replace " + destination_ + ": " + ec.message());
  }
  fs::rename(temp_, dest, ec);
  if (ec) {
    std::error_code ec2;
    if (!old.empty()) fs::rename(old, dest, ec2);  // put the previous result back
    throw Error("cannot move the result into " + destination_ + ": " + ec.message());
  }
  committed_ = true;
  if (!old.empty()) fs::remove_all(old, ec);
}

std::vector<std::string> list_files(const std::string& folder) {
  std::error_code ec;
  if (!fs::exists(folder, ec)) throw InputError("the folder " + folder + " does not exist");
  if (!fs::is_directory(folder, ec)) throw InputError(folder + " is not a folder");
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    if (entry.is_regular_file() && entry.path().filename().string()[0] != '.')
      files.push_back(entry.path().string());
  }
  if (ec) throw InputError("cannot read the folder " + folder + ": " + ec.message());
  std::sort(files.begin(), files.end());
  return files;
}

std::string extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  if (!e.empty() && e[0] == '.') e.erase(0, 1);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

std::string hash_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read " + path);
  XXH3_state_t* state = XXH3_createState();
  XXH3_64bits_reset(state);
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    XXH3_64bits_update(state, buf.data(), static_cast<size_t>(in.gcount()));
  }
  const uint64_t h = XXH3_64bits_digest(state);
  XXH3_freeState(state);
  return hex64(h);
}

std::string hash_string(const std::string& text) {
  return hex64(XXH3_64bits(text.data(), text.size()));
}

void write_text_atomic(const std::string& path, const std::string& text) {
  const std::string temp = path + ".partial-" + unique_suffix();
  {
    std::ofstream out(temp, std::ios::trunc);
    if (!out) throw Error("cannot write " + path);
    out << text;
    if (!out) throw Error("could not finish writing " + path + " (is the disk full?)");
  }
  std::error_code ec;
  fs::rename(temp, path, ec);
  if (ec) {
    fs::remove(temp, ec);
    throw Error("cannot write " + path);
  }
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open " + path + ": no such file");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace s3o
