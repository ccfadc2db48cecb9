#include "s3o/flow/flow.h"

#include <atomic>
#include <exception>
#include <mutex>
#include <set>

#include <opencv2/imgproc.hpp>
#include <opencv2/optflow.hpp>
#include <opencv2/video/tracking.hpp>

#include "s3o/core/error.h"

namespace s3o {

namespace {

const std::set<std::string> kMethods = {"dis", "farneback", "deepflow", "pcaflow", "tvl1", "rlof"};

int dis_preset(const std::string& name) {
  if (name == "ultrafast") return cv::DISOpticalFlow::PRESET_ULTRAFAST;
  if (name == "fast") return cv::DISOpticalFlow::PRESET_FAST;
  return cv::DISOpticalFlow::PRESET_MEDIUM;
}

cv::Mat to_gray(const cv::Mat& bgr) {
  if (bgr.channels() == 1) return bgr;
  cv::Mat g;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  return g;
}

}  // namespace

void FlowOptions::Check() const {
  if (!kMethods.count(method))
    throw InputError("unknown flow method '" + method +
                     "'; choose dis, farneback, deepflow, pcaflow, tvl1 or rlof");
  require(dis_preset == "ultrafast" || dis_preset == "fast" || dis_preset == "medium",
          "unknown DIS preset '" + dis_preset + "'; choose ultrafast, fast or medium");
  require(fb_alpha >= 0 && fb_beta >= 0,
          "the forward-backward thresholds must not be negative");
}

cv::Mat compute_flow(const cv::Mat& from, const cv::Mat& to, const FlowOptions& options) {
  CV_Assert(from.size() == to.size() && from.type() == to.type());
  cv::Mat flow;
  if (options.method == "dis") {
    auto dis = cv::DISOpticalFlow::create(dis_preset(options.dis_preset));
    dis->calc(to_gray(from), to_gray(to), flow);
  } else if (options.method == "farneback") {
    cv::calcOpticalFlowFarneback(to_gray(from), to_gray(to), flow, 0.5, 4, 15, 3, 5, 1.2, 0);
  } else if (options.method == "deepflow") {
    cv::optflow::createOptFlow_DeepFlow()->calc(to_gray(from), to_gray(to), flow);
  } else if (options.method == "pcaflow") {
    cv::optflow::createOptFlow_PCAFlow()->calc(to_gray(from), to_gray(to), flow);
  } else if (options.method == "tvl1") {
    cv::optflow::createOptFlow_DualTVL1()->calc(to_gray(from), to_gray(to), flow);
  } else if (options.method == "rlof") {
    // Dense RLOF wants colour images.
    cv::optflow::createOptFlow_DenseRLOF()->calc(from, to, flow);
  } else {
    throw InputError("unknown flow method '" + options.method + "'");
  }
  if (flow.type() != CV_32FC2) flow.convertTo(flow, CV_32FC2);
  // Guard against NaN from any method: an undefined flow is no flow (and it fails the
  // consistency check below, so nothing downstream trusts it).
  cv::patchNaNs(flow, 0);
  return flow;
}

cv::Mat warp_backward(const cv::Mat& image, const cv::Mat& flow) {
  CV_Assert(flow.type() == CV_32FC2);
  cv::Mat map(flow.size(), CV_32FC2);
  for (int y = 0; y < flow.rows; ++y) {
    const cv::Vec2f* f = flow.ptr<cv::Vec2f>(y);
    cv::Vec2f* m = map.ptr<cv::Vec2f>(y);
    for (int x = 0; x < flow.cols; ++x) m[x] = cv::Vec2f(x + f[x][0], y + f[x][1]);
  }
  cv::Mat out;
  cv::remap(image, out, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

cv::Mat consistency_mask(const cv::Mat& flow, const cv::Mat& back, const FlowOptions& options) {
  CV_Assert(flow.type() == CV_32FC2 && back.type() == CV_32FC2 && flow.size() == back.size());
  const cv::Mat back_at = warp_backward(back, flow);  // b(p + f(p))
  cv::Mat valid(flow.size(), CV_8UC1);
  const float W = static_cast<float>(flow.cols), H = static_cast<float>(flow.rows);
  for (int y = 0; y < flow.rows; ++y) {
    const cv::Vec2f* f = flow.ptr<cv::Vec2f>(y);
    const cv::Vec2f* b = back_at.ptr<cv::Vec2f>(y);
    uchar* v = valid.ptr<uchar>(y);
    for (int x = 0; x < flow.cols; ++x) {
      const float sx = f[x][0] + b[x][0], sy = f[x][1] + b[x][1];
      const float lhs = sx * sx + sy * sy;
      const float rhs = static_cast<float>(
          options.fb_alpha * (f[x].dot(f[x]) + b[x].dot(b[x])) + options.fb_beta);
      // A pixel that flows out of the frame has no partner to check against.
      const float tx = x + 0.5f + f[x][0], ty = y + 0.5f + f[x][1];
      const bool inside = tx >= 0 && ty >= 0 && tx < W && ty < H;
      v[x] = (inside && lhs <= rhs) ? 255 : 0;
    }
  }
  return valid;
}

Flow compute_video_flow(const std::vector<cv::Mat>& frames, const FlowOptions& options,
                        const Progress& progress) {
  options.Check();
  Flow out;
  const int pairs = static_cast<int>(frames.size()) - 1;
  if (pairs <= 0) return out;
  out.forward.resize(pairs);
  out.backward.resize(pairs);
  out.forward_valid.resize(pairs);
  out.backward_valid.resize(pairs);
  std::atomic<int> done{0};
  std::atomic<bool> stop{false};
  std::mutex error_mutex;
  std::exception_ptr error;
  // One task per pair and direction; each writes its own slot, so the result does not
  // depend on the order the threads take them in. Exceptions cannot cross OpenCV's
  // thread pool safely: keep the first and rethrow it here.
  cv::parallel_for_(cv::Range(0, 2 * pairs), [&](const cv::Range& r) {
    for (int k = r.start; k < r.end && !stop; ++k) {
      try {
        const int t = k / 2;
        if (k % 2 == 0) out.forward[t] = compute_flow(frames[t], frames[t + 1], options);
        else out.backward[t] = compute_flow(frames[t + 1], frames[t], options);
        const int n = ++done;
        if (n % 4 == 0 || n == 2 * pairs)
          progress.report("preprocess", 0.1 + 0.85 * n / (2.0 * pairs),
                          "optical flow " + std::to_string(n / 2) + "/" + std::to_string(pairs));
        else
          progress.check();
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        stop = true;
      }
    }
  });
  if (error) std::rethrow_exception(error);
  cv::parallel_for_(cv::Range(0, pairs), [&](const cv::Range& r) {
    for (int t = r.start; t < r.end; ++t) {
      out.forward_valid[t] = consistency_mask(out.forward[t], out.backward[t], options);
      out.backward_valid[t] = consistency_mask(out.backward[t], out.forward[t], options);
    }
  });
  return out;
}

}  // namespace s3o
