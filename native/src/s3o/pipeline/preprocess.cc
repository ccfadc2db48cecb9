#include "s3o/pipeline/preprocess.h"

#include <chrono>
#include <cstdlib>
#include <filesystem>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/core/npy.h"
#include "s3o/core/threads.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace s3o {

namespace {

// Bumped whenever the entry's layout or content changes, so old entries are not misread.
constexpr int kCacheFormat = 1;

// Stacks T same-sized CV_8U/CV_32F mats into one contiguous .npy of shape (T, H, W[, C]).
template <typename T>
void write_stack(const std::string& path, const std::vector<cv::Mat>& mats) {
  const int n = static_cast<int>(mats.size());
  const cv::Mat& m0 = mats.front();
  std::vector<int64_t> shape = {n, m0.rows, m0.cols};
  if (m0.channels() > 1) shape.push_back(m0.channels());
  NpyArray a;
  a.dtype = npy_dtype<T>();
  a.shape = shape;
  const size_t per = m0.total() * m0.elemSize();
  a.data.resize(per * n);
  for (int i = 0; i < n; ++i) {
    cv::Mat c = mats[i].isContinuous() ? mats[i] : mats[i].clone();
    std::memcpy(a.data.data() + per * i, c.data, per);
  }
  write_npy(path, a);
}

std::vector<cv::Mat> read_stack(const std::string& path, const std::string& dtype, int type) {
  NpyArray a = read_npy(path);
  if (a.dtype != dtype || a.shape.size() < 3) throw InputError(path + " is not a frame stack");
  const int n = static_cast<int>(a.shape[0]), rows = static_cast<int>(a.shape[1]),
            cols = static_cast<int>(a.shape[2]);
  const int channels = a.shape.size() > 3 ? static_cast<int>(a.shape[3]) : 1;
  if (CV_MAT_CN(type) != channels) throw InputError(path + " has the wrong number of channels");
  std::vector<cv::Mat> out(n);
  const size_t per = static_cast<size_t>(rows) * cols * a.itemsize() * channels;
  for (int i = 0; i < n; ++i) {
    out[i].create(rows, cols, type);
    std::memcpy(out[i].data, a.data.data() + per * i, per);
  }
  return out;
}

std::string cache_key(const PreprocessOptions& o) {
  json settings = {{"format", kCacheFormat},
                   {"working_size", o.footage.working_size},
                   {"subject_size", o.footage.subject_size},
                   {"fps", o.footage.fps ? json(*o.footage.fps) : json(nullptr)},
                   {"flow", o.flow.method},
                   {"dis_preset", o.flow.dis_preset},
                   {"fb_alpha", o.flow.fb_alpha},
                   {"fb_beta", o.flow.fb_beta}};
  return hash_string(footage_fingerprint(o.footage) + "|" + settings.dump());
}

void write_entry(const std::string& entry, const Preprocessed& p, const PreprocessOptions& o) {
  AtomicFolder folder(entry);
  const Footage& f = p.footage;
  json meta = {{"format", kCacheFormat},
               {"frames", f.frame_names},
               {"original_size", {f.original_size.width, f.original_size.height}},
               {"working_size", {f.working_size.width, f.working_size.height}},
               {"scale", f.scale},
               {"fps", f.fps ? json(*f.fps) : json(nullptr)},
               {"footage", o.footage.footage},
               {"masks", o.footage.masks},
               {"flow", o.flow.method},
               {"timings", p.timings}};
  write_stack<uint8_t>(folder.file("frames.npy"), f.frames);
  write_stack<uint8_t>(folder.file("masks.npy"), f.masks);
  std::vector<int32_t> boxes;
  for (const auto& b : f.bboxes) boxes.insert(boxes.end(), {b.x, b.y, b.width, b.height});
  write_npy<int32_t>(folder.file("bboxes.npy"), boxes.data(),
                     {static_cast<int64_t>(f.bboxes.size()), 4});
  if (!p.flow.forward.empty()) {
    write_stack<float>(folder.file("flow_forward.npy"), p.flow.forward);
    write_stack<float>(folder.file("flow_backward.npy"), p.flow.backward);
    write_stack<uint8_t>(folder.file("valid_forward.npy"), p.flow.forward_valid);
    write_stack<uint8_t>(folder.file("valid_backward.npy"), p.flow.backward_valid);
  }
  // meta.json last: its presence says the entry is complete.
  write_text_atomic(folder.file("meta.json"), meta.dump(1));
  folder.commit();
}

Preprocessed read_entry(const std::string& entry) {
  Preprocessed p;
  json meta = json::parse(read_text(entry + "/meta.json"));
  if (meta.value("format", 0) != kCacheFormat) throw InputError("old cache format");
  Footage& f = p.footage;
  f.frame_names = meta["frames"].get<std::vector<std::string>>();
  f.original_size = cv::Size(meta["original_size"][0], meta["original_size"][1]);
  f.working_size = cv::Size(meta["working_size"][0], meta["working_size"][1]);
  f.scale = meta["scale"];
  if (!meta["fps"].is_null()) f.fps = meta["fps"].get<double>();
  f.frames = read_stack(entry + "/frames.npy", "|u1", CV_8UC3);
  f.masks = read_stack(entry + "/masks.npy", "|u1", CV_8UC1);
  NpyArray boxes = read_npy(entry + "/bboxes.npy", "<i4", 2);
  for (int64_t i = 0; i < boxes.shape[0]; ++i) {
    const int32_t* b = boxes.as<int32_t>() + 4 * i;
    f.bboxes.emplace_back(b[0], b[1], b[2], b[3]);
  }
  if (f.frames.size() > 1) {
    p.flow.forward = read_stack(entry + "/flow_forward.npy", "<f4", CV_32FC2);
    p.flow.backward = read_stack(entry + "/flow_backward.npy", "<f4", CV_32FC2);
    p.flow.forward_valid = read_stack(entry + "/valid_forward.npy", "|u1", CV_8UC1);
    p.flow.backward_valid = read_stack(entry + "/valid_backward.npy", "|u1", CV_8UC1);
  }
  const size_t T = f.frame_names.size();
  if (f.frames.size() != T || f.masks.size() != T || f.bboxes.size() != T ||
      p.flow.forward.size() + 1 != std::max<size_t>(T, 1))
    throw InputError("the cache entry " + entry + " is inconsistent");
  p.cache_entry = entry;
  p.from_cache = true;
  return p;
}

}  // namespace

void PreprocessOptions::Check() const {
  footage.Check();
  flow.Check();
  require(threads >= 0 && threads <= 256, "the thread count must be between 0 (all cores) and 256");
}

std::string resolve_cache_dir(const std::string& cache_dir) {
  if (!cache_dir.empty()) return fs::absolute(cache_dir).lexically_normal().string();
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg)
    return (fs::path(xdg) / "s3o").string();
  if (const char* home = std::getenv("HOME"); home && *home)
    return (fs::path(home) / ".cache" / "s3o").string();
  return (fs::temp_directory_path() / "s3o-cache").string();
}

std::string preprocess_cache_entry(const PreprocessOptions& options) {
  return resolve_cache_dir(options.cache_dir) + "/preprocess-" + cache_key(options);
}

Preprocessed preprocess(const PreprocessOptions& options, const Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  options.Check();
  set_thread_count(options.threads);
  progress.report("preprocess", 0, "checking the cache");
  const std::string entry = preprocess_cache_entry(options);
  if (is_regular_file(entry + "/meta.json")) {
    try {
      const auto t0 = std::chrono::steady_clock::now();
      Preprocessed p = read_entry(entry);
      p.timings["cache_read_s"] =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      p.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      progress.report("preprocess", 1, "reused the cached footage and flow");
      return p;
    } catch (const InputError&) {
      // A damaged or outdated entry is recomputed and replaced.
      progress.report("preprocess", 0, "the cache entry is damaged; computing it again");
    } catch (const json::exception&) {
      progress.report("preprocess", 0, "the cache entry is damaged; computing it again");
    }
  }
  Preprocessed p;
  auto since = [](std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  auto t0 = std::chrono::steady_clock::now();
  p.footage = load_footage(options.footage, progress.sub(0, 0.1));
  p.timings["read_s"] = since(t0);
  t0 = std::chrono::steady_clock::now();
  p.flow = compute_video_flow(p.footage.frames, options.flow, progress);
  p.timings["flow_s"] = since(t0);
  t0 = std::chrono::steady_clock::now();
  progress.report("preprocess", 0.96, "writing the cache");
  const std::string cache_dir = resolve_cache_dir(options.cache_dir);
  std::error_code ec;
  fs::create_directories(cache_dir, ec);
  if (ec) throw InputError("cannot create the cache folder " + cache_dir + ": " + ec.message());
  write_entry(entry, p, options);
  p.cache_entry = entry;
  p.timings["write_s"] = since(t0);
  p.seconds = since(start);
  progress.report("preprocess", 1, "preprocessed " + std::to_string(p.footage.num_frames()) +
                                       " frames");
  return p;
}

}  // namespace s3o
