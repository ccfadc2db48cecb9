// The coarse fit (paper 3.2, "we deform the ... surface ... supervised by silhouette and
// part silhouette losses"; issue 4 step 5): the coarse mesh, its bones and skin and the
// camera guess fitted to the canonical frame and a few neighbours. ICP style: the model is
// rendered, silhouette correspondences are found, a Ceres solve moves
// - the focal length (with a prior at the guess),
// - the canonical frame's root pose unless hold_canonical_view (its bones stay at rest: it
//   defines the rest pose),
// - the neighbours' root and bone rotations,
// - the canonical shape (per-vertex positions, with the Laplacian of their displacement and
//   the symmetry about z = 0 as regularisers; their depth is set back after each round),
// and the correspondences are re-found. The first rounds move only the camera and the
// motion, so that the shape does not absorb a misplaced camera. Part silhouettes (the part
// masks of the 2D skeleton's branches, standing in for DINO parts) pull the vertices
// dominated by bone b into bone b's region. The fitted shape's skin comes from the Gaussian
// bones carried with their vertices (carry_gaussian_bones, articulation/skinning.h). At the
// end every other frame gets a root pose of its own (a short root-only fit propagated
// outwards), so the coarse bundle already follows the subject.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "s3o/articulation/skinning.h"
#include "s3o/coarse/coarse_shape.h"
#include "s3o/core/progress.h"
#include "s3o/fine/energy_solve.h"
#include "s3o/flow/flow.h"
#include "s3o/footage/footage.h"
#include "s3o/pipeline/model.h"

namespace s3o {

struct CoarseFitOptions {
  int neighbours = 2;      // frames on each side of the canonical frame that take part
  int neighbour_step = 1;  // their spacing in frames
  // Their data terms' weight against the canonical frame's: they add views of the shape
  // but start from the canonical frame's bones, so they must not outvote it.
  double neighbour_weight = 0.3;
  // The canonical frame keeps the lift's side view (its root pose is not solved for): a
  // silhouette seen from the side barely changes when the body turns about the vertical
  // (cos 20 degrees = 0.94), so a free root drifts there, and the fine phase, which tracks
  // every frame outwards from it, inherits the error (horse-gallop: 19 degrees of yaw).
  bool hold_canonical_view = true;
  // The shape keeps the lift's depth (canonical z, toward the canonical camera): the side
  // view does not see it and the neighbours see it only weakly, so limbs drifted across
  // the body (creature-s2: both lower front legs by a tenth of the body length, each onto
  // the other's side), which misplaces them in every other view.
  bool hold_shape_depth = true;
  int rigid_rounds = 2;    // first rounds: camera and motion only
  int rounds = 7;          // ICP rounds in all
  int iterations = 10;     // Levenberg-Marquardt iterations per round
  bool use_flow = true;    // flow terms between the canonical frame and its neighbours
  // Root poses for every frame outside the fitted window (rounds of a root-only fit
  // each, propagated outwards from the window); 0 copies the nearest fitted pose.
  int root_rounds = 2;
  EnergyOptions energy = default_energy();
  // Optional part silhouettes of the canonical frame: CV_32SC1, 0 on the background, part
  // ids elsewhere (CoarseShape::canonical_parts), and the part id of each bone (B entries,
  // <= 0: none; bone b's part in CoarseShape::canonical_parts is b + 1).
  cv::Mat part_labels;
  std::vector<int> bone_part;
  int threads = 0;         // Ceres threads; 0 = all cores

  static EnergyOptions default_energy();
  void Check() const;      // throws InputError naming the setting
};

// The model a coarse shape starts the fit with: the lifted skeleton and its symmetric
// bones, the Gaussian bones of the skeleton and the mesh's skin weights from them, the
// camera guess (focal length, principal point at the working image's centre) and its
// similarity as the root pose of every frame (R, t / scale). T = footage.num_frames().
// Throws InputError when the shape has no mesh or skeleton.
ArticulatedModel coarse_model_from_shape(const CoarseShape& shape, const Footage& footage,
                                         const SkinningOptions& skinning = {});

// Sets options->part_labels and bone_part from the coarse shape's canonical parts.
void use_coarse_parts(const CoarseShape& shape, CoarseFitOptions* options);

// The fit (see the top). `initial` must have one pose per frame of `footage`; `flow` may
// be empty (no flow terms). Reports progress as phase "coarse", checks cancel at least
// twice a second. Throws InputError when the canonical frame's mask is empty or tiny.
ArticulatedModel fit_coarse_model(const ArticulatedModel& initial, const Footage& footage,
                                  const Flow& flow, const CoarseFitOptions& options = {},
                                  const Progress& progress = {});

}  // namespace s3o
