#include "s3o/energies/silhouette_outside.h"

#include <cmath>

#include "s3o/energies/subsample.h"

namespace s3o {

void SilhouetteOutsideOptions::Check() const {
  require(weight >= 0 && std::isfinite(weight), "silhouette outside weight must be non-negative");
  check_stride(stride, "silhouette outside stride");
}

std::vector<int> silhouette_outside_vertices(const std::vector<int>& outline,
                                             const std::vector<uint8_t>& in_front,
                                             const SilhouetteOutsideOptions& options) {
  options.Check();
  std::vector<int> out;
  for (int n : every_kth(outline, options.stride, options.offset)) {
    if (n < 0 || n >= static_cast<int>(in_front.size()))
      throw InputError("an outline vertex index is out of range");
    if (in_front[n]) out.push_back(n);
  }
  return out;
}

}  // namespace s3o
