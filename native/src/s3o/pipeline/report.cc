#include "s3o/pipeline/report.h"

#include <filesystem>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "s3o/core/files.h"

using nlohmann::json;

namespace s3o {

json preprocess_summary(const Preprocessed& p) {
  const Footage& f = p.footage;
  // The share of foreground pixels whose forward flow passes the consistency check: a
  // quick reading of how trustworthy the flow is on the subject.
  double reliable = 0, total = 0;
  for (size_t t = 0; t < p.flow.forward_valid.size(); ++t) {
    total += cv::countNonZero(f.masks[t]);
    reliable += cv::countNonZero(f.masks[t] & p.flow.forward_valid[t]);
  }
  return {{"frames", f.num_frames()},
          {"original_size", {f.original_size.width, f.original_size.height}},
          {"working_size", {f.working_size.width, f.working_size.height}},
          {"scale", f.scale},
          // The subject's size at the working resolution in its smaller frames, in pixels
          // across (what FootageOptions::subject_size is held to).
          {"subject_pixels", smaller_frames_size(subject_sizes(f.masks))},
          {"fps", f.fps ? json(*f.fps) : json(nullptr)},
          {"cache_entry", p.cache_entry},
          {"from_cache", p.from_cache},
          {"seconds", p.seconds},
          {"timings", p.timings},
          {"flow_reliable_on_subject", total > 0 ? reliable / total : 0.0}};
}

void write_preprocess_report(const std::string& out, const Preprocessed& p) {
  AtomicFolder folder(out);
  std::filesystem::create_directories(folder.file("debug"));
  const Footage& f = p.footage;
  const int T = f.num_frames();
  for (int t : {0, T / 2, T - 2}) {
    if (t < 0 || t + 1 >= T) continue;
    cv::Mat picture = f.frames[t].clone();
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(f.masks[t].clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::drawContours(picture, contours, -1, cv::Scalar(0, 255, 0), 1);
    cv::Mat flow = flow_to_color(p.flow.forward[t], p.flow.forward_valid[t]);
    cv::Mat both;
    cv::hconcat(picture, flow, both);
    char name[64];
    std::snprintf(name, sizeof name, "debug/flow_%05d.png", t);
    cv::imwrite(folder.file(name), both);
  }
  write_text_atomic(folder.file("preprocess.json"), preprocess_summary(p).dump(1));
  folder.commit();
}

}  // namespace s3o
