// Silhouette, mesh -> mask (the paper's L_silhouette, first direction): a posed vertex
// that projects outside the mask is pulled in along the mask's distance field,
//   r = weight * max(D(pi(X)), 0),
// D the signed distance to the mask's edge (render/distance_field.h). Use it on the
// outline vertices of the posed mesh (render/silhouette.h), re-found between solves;
// inside the mask it is 0 and pulls nothing.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "s3o/energies/projection.h"
#include "s3o/render/distance_field.h"

namespace s3o {

struct SilhouetteOutsideTerm {
  static constexpr int kNumPoints = 1;
  static constexpr int kNumResiduals = 1;
  static constexpr bool kUsesFocal = true;

  std::shared_ptr<const DistanceField> field;  // of frame t's mask, working resolution
  FocalProjection projection;
  double weight = 1.0;

  template <typename T>
  bool operator()(const T* focal, const T* const* X, T* residual) const {
    T uv[2];
    if (!projection(focal, X[0], uv)) return false;
    const T d = (*field)(uv[0], uv[1]);
    residual[0] = scalar_part(d) > 0 ? T(weight) * d : T(0);
    return true;
  }
};

struct SilhouetteOutsideOptions {
  double weight = 1.0;
  int stride = 1;  // every k-th outline vertex
  int offset = 0;  // which of the k (e.g. the frame index, so frames take turns)
  void Check() const;  // throws InputError naming the setting
};

// The vertices to give a residual: of `outline` (render/outline_vertices), every
// stride-th starting at offset % stride, keeping only those in front of the camera.
std::vector<int> silhouette_outside_vertices(const std::vector<int>& outline,
                                             const std::vector<uint8_t>& in_front,
                                             const SilhouetteOutsideOptions& options);

}  // namespace s3o
