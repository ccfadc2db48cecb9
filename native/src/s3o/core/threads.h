// The thread count of a phase: 0 means all cores. Applied to OpenCV's pool; Ceres solves
// take the same number through their options.
#pragma once

#include <algorithm>
#include <thread>

#include <opencv2/core.hpp>

namespace s3o {

inline int resolve_threads(int threads) {
  return threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

inline void set_thread_count(int threads) { cv::setNumThreads(resolve_threads(threads)); }

}  // namespace s3o
