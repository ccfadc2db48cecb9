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

// The same pull on the faces: a face whose projected centroid lies outside the mask is
// pulled in at its centroid (the mean of its three posed vertices),
//   r = weight * max(D(pi((X0 + X1 + X2) / 3)), 0).
// Outline vertices alone miss a face stretched across a gap of the mask (two legs whose
// skin is dragged into a web between them: every vertex is on a leg, inside the mask, and
// the face covers the background between them); this term sees it.
struct SilhouetteOutsideFaceTerm {
  static constexpr int kNumPoints = 3;
  static constexpr int kNumResiduals = 1;
  static constexpr bool kUsesFocal = true;

  std::shared_ptr<const DistanceField> field;
  FocalProjection projection;
  double weight = 1.0;

  template <typename T>
  bool operator()(const T* focal, const T* const* X, T* residual) const {
    T c[3];
    for (int i = 0; i < 3; ++i) c[i] = (X[0][i] + X[1][i] + X[2][i]) / T(3);
    T uv[2];
    if (!projection(focal, c, uv)) return false;
    const T d = (*field)(uv[0], uv[1]);
    residual[0] = scalar_part(d) > 0 ? T(weight) * d : T(0);
    return true;
  }
};

struct SilhouetteOutsideFaceOptions {
  double margin = 1.0;  // pixels outside the mask a centroid must be (the mask's own fringe is free)
  int stride = 1;       // every k-th such face
  int offset = 0;
  void Check() const;   // throws InputError naming the setting
};

// The faces (rows of F, M x 3) whose three vertices are in front of the camera and whose
// projected centroid (the mean of the vertices' uv, N x 2) lies more than `margin` pixels
// outside the mask of `field`; every stride-th of them.
std::vector<int> silhouette_outside_faces(const Eigen::MatrixXi& F, const Eigen::MatrixXd& uv,
                                          const std::vector<uint8_t>& in_front, const DistanceField& field,
                                          const SilhouetteOutsideFaceOptions& options = {});

}  // namespace s3o
