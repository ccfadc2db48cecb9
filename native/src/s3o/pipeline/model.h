// The articulated model that the phases hand on to each other: the canonical shape, the
// skeleton with its Gaussian bones and skin weights, the camera and the motion of every
// frame. Saved in the cache between phases and turned into the bundle at the end.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "s3o/articulation/kinematics.h"
#include "s3o/articulation/skeleton.h"
#include "s3o/articulation/skinning.h"
#include "s3o/bundle/bundle.h"
#include "s3o/footage/footage.h"
#include "s3o/render/camera.h"

namespace s3o {

struct ArticulatedModel {
  Eigen::MatrixXd vertices;   // N x 3, canonical space
  Eigen::MatrixXi faces;      // M x 3, counter-clockwise seen from outside
  Skeleton skeleton;          // B bones, parents first
  std::vector<std::array<int, 2>> symmetric_bones;  // pairs mirrored across z = 0
  GaussianBones gaussians;    // B ellipsoids of the skinning
  Eigen::MatrixXd weights;    // N x B, rows summing to 1, at most 4 nonzeros
  PinholeCamera camera;       // one camera for the clip, working pixels
  std::vector<FramePose> poses;  // T, root motion and bone rotations of each frame
  int canonical_frame = 0;

  int num_frames() const { return static_cast<int>(poses.size()); }
  int num_vertices() const { return static_cast<int>(vertices.rows()); }
  // Throws Error when the parts do not agree (shapes, bone counts, a bad skeleton).
  void Check() const;
};

// Camera-space vertices of frame t (N x 3).
Eigen::MatrixXd posed_vertices(const ArticulatedModel& model, int t);

// The bundle of a model for the footage it was fitted to (sizes, names, fps and the
// scale back to original pixels). `phases`: seconds per phase; `settings`: the run's.
Bundle make_bundle(const ArticulatedModel& model, const Footage& footage,
                   const nlohmann::json& phases, const nlohmann::json& settings);

// Writes the model into `folder` (files model.json and *.npy; the caller makes the folder
// atomic) and reads it back; InputError naming the file when one is missing or damaged.
void save_model(const std::string& folder, const ArticulatedModel& model);
ArticulatedModel load_model(const std::string& folder);

}  // namespace s3o
