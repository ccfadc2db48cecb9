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

void SilhouetteOutsideFaceOptions::Check() const {
  require(margin >= 0 && std::isfinite(margin), "silhouette outside face margin must be non-negative");
  check_stride(stride, "silhouette outside face stride");
}

std::vector<int> silhouette_outside_faces(const Eigen::MatrixXi& F, const Eigen::MatrixXd& uv,
                                          const std::vector<uint8_t>& in_front, const DistanceField& field,
                                          const SilhouetteOutsideFaceOptions& options) {
  options.Check();
  const int N = static_cast<int>(uv.rows());
  if (static_cast<int>(in_front.size()) != N || uv.cols() != 2)
    throw InputError("the projections and the in-front flags must have one row per vertex");
  std::vector<int> out;
  int count = 0;
  for (int f = 0; f < F.rows(); ++f) {
    bool ok = true;
    double u = 0, v = 0;
    for (int k = 0; k < 3; ++k) {
      const int n = F(f, k);
      if (n < 0 || n >= N) throw InputError("a face's vertex index is out of range");
      ok = ok && in_front[n];
      u += uv(n, 0) / 3.0;
      v += uv(n, 1) / 3.0;
    }
    if (!ok || !std::isfinite(u) || !std::isfinite(v)) continue;
    if (!(field.value(u, v) > options.margin)) continue;
    if (keep_kth(count++, options.stride, options.offset)) out.push_back(f);
  }
  return out;
}

}  // namespace s3o
