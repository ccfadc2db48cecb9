// 2D optical flow warping for bone motion (paper 3.3, eq. 2): the 2D motion of bone b
// from frame t to t + 1 as the skin-weighted sum of its visible vertices' surface flow,
//   F^B_b = sum_n W[n, b] F^S_n V_n,
// F^S the flow at each vertex's projection (energies/surface_flow), V the visibility
// matrix of frame t (render/vertex_visibility). The skeleton update compares these
// between bones (cosine similarity) to merge bones that move as one.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace s3o {

// W: N x B; surface_flow: N x 2; visible: N. Returns B x 2 (a bone with no visible
// vertex gets 0). Throws InputError when the shapes do not agree.
Eigen::MatrixXd bone_flow(const Eigen::MatrixXd& W, const Eigen::MatrixXd& surface_flow,
                          const std::vector<uint8_t>& visible);

}  // namespace s3o
