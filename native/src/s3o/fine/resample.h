// Even resampling of the canonical mesh (paper appendix "Even Resampling"): as legs grow
// in the fine phase, their few vertices stretch; every so often the canonical surface is
// remeshed with evenly spread vertices (remesh/remesh.h, CGAL isotropic remeshing). The
// skin weights come from the Gaussian bones, so they are recomputed on the new vertices;
// the motion (per-frame root and bone rotations) carries over unchanged, and so the posed
// surface of every frame stays where it was.
#pragma once

#include "s3o/articulation/skinning.h"
#include "s3o/fine/energy_solve.h"
#include "s3o/pipeline/model.h"
#include "s3o/remesh/remesh.h"

namespace s3o {

struct ResampleOptions {
  int target_vertices = 0;  // 0: the mesh's current vertex count
  RemeshOptions remesh;
  SkinningOptions skinning;
  void Check() const;  // throws InputError naming the setting
};

// The model with its canonical mesh resampled and its weights recomputed. Throws
// InputError when the mesh cannot be remeshed (not a closed 2-manifold).
ArticulatedModel resample_model(const ArticulatedModel& model, const ResampleOptions& options = {});

// The same on a fit state (refreshed; the displacement terms' reference becomes the
// resampled shape).
void resample_state(FitState& state, const ResampleOptions& options = {}, double rigidity_lambda = 0.1);

}  // namespace s3o
