// The coarse shape phase up to the fit (paper 3.2, Algorithm 1 lines 1-4): the 2D
// skeleton of every frame, the canonical frame, the lifted 3D skeleton and the coarse
// mesh, with the part masks of the canonical frame and the canonical frame's camera
// guess. The coarse fit (silhouettes, part silhouettes, regularisers) starts from this.
//
// Canonical space and its units: see coarse/lift.h (body length about 1, y up, z toward
// the canonical frame's camera, z = 0 the plane of symmetry).
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "s3o/coarse/canonical_frame.h"
#include "s3o/coarse/coarse_mesh.h"
#include "s3o/coarse/lift.h"
#include "s3o/core/progress.h"
#include "s3o/footage/footage.h"
#include "s3o/skeleton2d/skeleton2d.h"

namespace s3o {

struct CoarseOptions {
  Skeleton2DOptions skeleton2d;
  CanonicalFrameOptions canonical;
  LiftOptions lift;
  CoarseMeshOptions mesh;

  void Check() const;  // throws InputError naming the setting at fault
};

struct CoarseShape {
  int canonical_frame = -1;
  CanonicalFrameChoice canonical;       // ratios of all frames, the candidates, why
  std::vector<Skeleton2D> skeletons2d;  // T, one per frame, working pixels
  LiftedSkeleton lifted;                // 3D skeleton, symmetric pairs, camera guess
  std::vector<RoundCone> capsules;      // B, the round cone of each bone
  Eigen::MatrixXd V;                    // N x 3 coarse mesh, canonical space
  Eigen::MatrixXi F;                    // M x 3, counter-clockwise seen from outside
  // CV_32SC1 of the canonical frame: 0 on the background, b + 1 on the pixels of bone b's
  // part (the nearest 2D skeleton edge), standing in for DINO part clusters.
  cv::Mat canonical_parts;
  std::map<std::string, double> seconds;  // wall time of "skeleton2d", "canonical", "lift", "mesh"
};

// Runs steps 1 to 4 of the coarse phase on `footage` (its working-resolution frames and
// masks). Reports progress as phase "coarse" and can be cancelled. Throws InputError
// naming the frame when a mask is empty or does not match its frame.
CoarseShape build_coarse_shape(const Footage& footage, const CoarseOptions& options = {},
                               const Progress& progress = {});

// Part masks of the lifted skeleton's bones on the canonical frame: CV_32SC1, 0 on the
// background, b + 1 on the pixels of bone b (from part_labels of its 2D edges).
cv::Mat bone_part_labels(const cv::Mat& mask, const Skeleton2D& canonical_skeleton,
                         const LiftedSkeleton& lifted);

// Debug picture: the mesh (V, F in canonical space) projected through `camera` over
// `frame` (CV_8UC3) as a tinted silhouette with its outline, and the bones as lines
// (near side green, far side red, middle white). Returns CV_8UC3.
cv::Mat draw_coarse_overlay(const cv::Mat& frame, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                            const LiftedSkeleton& lifted, const CameraGuess& camera);

}  // namespace s3o
