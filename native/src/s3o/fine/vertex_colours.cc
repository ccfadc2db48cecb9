#include "s3o/fine/vertex_colours.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "s3o/core/error.h"
#include "s3o/fine/shape_symmetry.h"
#include "s3o/render/image_sampling.h"

namespace s3o {

std::vector<int> texture_vertices(const FitState& state, const FrameRender& r, const FrameObservation& o,
                                  bool coloured_only) {
  std::vector<int> out;
  const int N = state.num_vertices();
  if (!o.usable || !o.field || static_cast<int>(r.visible.size()) != N) return out;
  if (coloured_only && (state.colours.rows() != N || static_cast<int>(state.coloured.size()) != N)) return out;
  const Eigen::MatrixXd normals = vertex_normals(r.posed, state.faces);
  for (int n = 0; n < N; ++n) {
    if (!r.visible[n] || !r.in_front[n] || (coloured_only && !state.coloured[n])) continue;
    if (!((*o.field)(r.uv(n, 0), r.uv(n, 1)) <= -kTextureInset)) continue;
    const Eigen::Vector3d X = r.posed.row(n).transpose();
    const double facing = std::abs(normals.row(n).dot(X)) / std::max(X.norm(), 1e-12);
    if (facing >= kTextureFacing) out.push_back(n);
  }
  return out;
}

int estimate_vertex_colours(FitState& state, const Observations& obs, const std::vector<int>& frames,
                            const std::shared_ptr<const RayDevice>& device) {
  const int N = state.num_vertices();
  for (int t : frames)
    if (t < 0 || t >= state.num_frames() || t >= obs.num_frames())
      throw InputError("frame " + std::to_string(t) + " is not in the clip");
  std::vector<std::vector<Eigen::Vector3d>> seen(N);
  for (int t : frames) {
    const FrameObservation& o = obs.frames[t];
    if (!o.texture || !o.usable) continue;
    const FrameRender r = render_frame(state, t, true, device);
    for (int n : texture_vertices(state, r, o, false)) {
      Eigen::Vector3d c;
      sample_bilinear<3>(*o.texture, r.uv(n, 0), r.uv(n, 1), c.data());
      seen[n].push_back(c);
    }
  }
  state.colours.setZero(N, 3);
  state.coloured.assign(N, 0);
  int count = 0;
  for (int n = 0; n < N; ++n) {
    std::vector<Eigen::Vector3d>& s = seen[n];
    if (s.empty()) continue;
    for (int c = 0; c < 3; ++c) {
      std::vector<double> v(s.size());
      for (size_t k = 0; k < s.size(); ++k) v[k] = s[k][c];
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      state.colours(n, c) = v[v.size() / 2];
    }
    state.coloured[n] = 1;
    ++count;
  }
  return count;
}

}  // namespace s3o
