// Texture (issue 5's "vertex colours against the frames"): a vertex visible in frame t
// shows, at its projection, the colour it was seen with,
//   r = weight * (I_t(pi(X^t)) - c)     (3 residuals),
// I_t frame t's texture image (texture_image: CIELAB, lightness halved, blurred so that
// the slope reaches a few pixels), sampled bilinearly, and c the vertex's colour in the
// same space (fine/vertex_colours.h). Where the silhouette cannot tell a body's front
// from its back, or which side of it a limb is on, the colours can: a red top is not
// grey jeans. Pair it with a robust loss (make_loss): shading, specular light and
// occluders break colour constancy.
#pragma once

#include <memory>

#include <opencv2/core.hpp>

#include "s3o/energies/projection.h"

namespace s3o {

struct TextureTerm {
  static constexpr int kNumPoints = 1;
  static constexpr int kNumResiduals = 3;
  static constexpr bool kUsesFocal = true;

  std::shared_ptr<const cv::Mat> image;  // texture_image of frame t, CV_32FC3, working resolution
  FocalProjection projection;
  double colour[3] = {0, 0, 0};          // the vertex's colour, texture_image's space
  double weight = 1.0;

  template <typename T>
  bool operator()(const T* focal, const T* const* X, T* residual) const {
    T uv[2], c[3];
    if (!projection(focal, X[0], uv)) return false;
    sample_bilinear<3>(*image, uv[0], uv[1], c);
    for (int k = 0; k < 3; ++k) residual[k] = T(weight) * (c[k] - T(colour[k]));
    return true;
  }
};

// The texture image of one BGR frame (CV_8UC3): CIELAB with L / 200, a / 100, b / 100
// (lightness counts half: it is what shading changes), Gaussian-blurred with `blur`
// pixels of standard deviation (0: none). CV_32FC3, the frame's size. Throws InputError
// for another image type.
cv::Mat texture_image(const cv::Mat& bgr, double blur = 2.0);

}  // namespace s3o
