// The vertices' colours for the texture term (energies/texture.h): each vertex takes the
// per-channel median of the texture image at its projection over the given frames where
// it shows its colour (texture_vertices). A vertex never seen so has no colour, and the
// texture term leaves it out.
#pragma once

#include <memory>
#include <vector>

#include "s3o/fine/energy_solve.h"
#include "s3o/fine/observations.h"
#include "s3o/render/ray_scene.h"

namespace s3o {

// The vertices of a frame whose colour can be trusted: visible (the render's visibility
// matrix, which `render` must hold), in front, projecting at least kTextureInset pixels
// inside the mask (the blurred image mixes in the background nearer the edge), and facing
// the camera at kTextureFacing or more (at a grazing angle a vertex's pixel shows the
// surface beside it). With `coloured_only`, only vertices that have a colour.
constexpr double kTextureInset = 1.5;
constexpr double kTextureFacing = 0.5;  // |cos| of the angle between normal and line of sight
std::vector<int> texture_vertices(const FitState& state, const FrameRender& render, const FrameObservation& frame,
                                  bool coloured_only);

// Sets state.colours (N x 3) and state.coloured (N) from `frames` (frames without a
// texture image or a usable mask are skipped). Returns the number of coloured vertices.
// Throws InputError for a frame that is not in the clip.
int estimate_vertex_colours(FitState& state, const Observations& observations, const std::vector<int>& frames,
                            const std::shared_ptr<const RayDevice>& device = nullptr);

}  // namespace s3o
