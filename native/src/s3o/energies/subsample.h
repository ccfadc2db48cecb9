// Subsampling that keeps the number of residuals in proportion: every stride-th item,
// starting at offset % stride (pass the frame index as offset so that successive frames
// use different items and together cover all of them).
#pragma once

#include <string>
#include <vector>

#include "s3o/core/error.h"

namespace s3o {

inline bool keep_kth(int index, int stride, int offset) {
  const int s = stride < 1 ? 1 : stride;
  const int o = ((offset % s) + s) % s;
  return (index % s) == o;
}

template <typename Item>
std::vector<Item> every_kth(const std::vector<Item>& items, int stride, int offset) {
  std::vector<Item> out;
  for (int i = 0; i < static_cast<int>(items.size()); ++i)
    if (keep_kth(i, stride, offset)) out.push_back(items[i]);
  return out;
}

inline void check_stride(int stride, const char* name) {
  require(stride >= 1, std::string(name) + " must be at least 1");
}

}  // namespace s3o
