// The reconstruction bundle (../shared/BUNDLE.md): one folder of .npy arrays and a JSON
// file that the add-on, the evaluators and users' scripts all read.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

namespace s3o {

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowMatrixXi = Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct BundleBone {
  std::string name;
  int parent = -1;           // index of the parent bone, -1 for the root
  Eigen::Vector3f head;      // canonical space
  Eigen::Vector3f tail;      // canonical space
};

struct Bundle {
  int image_width = 0, image_height = 0;     // original input frames, pixels
  std::optional<double> fps;
  std::vector<std::string> frames;           // T frame names
  std::vector<BundleBone> bones;             // B bones, parents before children
  RowMatrixXf canonical_vertices;            // N x 3
  RowMatrixXi faces;                         // F x 3, counter-clockwise seen from outside
  RowMatrixXf skin_weights;                  // N x B, rows >= 0 summing to 1
  std::vector<std::vector<Eigen::Matrix4f>> bone_transforms;  // T x B, canonical -> camera
  std::vector<RowMatrixXf> posed_vertices;   // T x (N x 3), camera space
  std::vector<Eigen::Matrix3f> intrinsics;   // T, original pixels
  nlohmann::json phases = nlohmann::json::object();    // phase name -> seconds
  nlohmann::json settings = nlohmann::json::object();  // the settings of the run
  nlohmann::json extra = nlohmann::json::object();     // further top-level keys

  int num_frames() const { return static_cast<int>(frames.size()); }
  int num_bones() const { return static_cast<int>(bones.size()); }
  int num_vertices() const { return static_cast<int>(canonical_vertices.rows()); }
};

// posed_vertices from the skinning: X_t[n] = sum_b W[n, b] (G[t, b] @ [X[n], 1])[:3].
std::vector<RowMatrixXf> linear_blend_skinning(const RowMatrixXf& canonical_vertices,
                                               const RowMatrixXf& skin_weights,
                                               const std::vector<std::vector<Eigen::Matrix4f>>&
                                                   bone_transforms);

// Throws Error with a sentence when the bundle breaks the contract: shapes that do not
// agree, weights that are negative or do not sum to 1, a skeleton that is not a tree with
// one root whose parents come first, names not unique, non-finite values, or posed
// vertices that LBS does not reproduce to 1e-4 of the body's extent.
void validate_bundle(const Bundle& bundle);

// Writes the bundle to `dir` through a temporary sibling folder renamed into place.
// An existing `dir` is replaced only when it is empty or was written by S3O; otherwise
// InputError, and nothing is touched. Validates first. `extra(folder)`, when given, adds
// further files (debug pictures) to the temporary folder before it is renamed.
void write_bundle(const std::string& dir, const Bundle& bundle,
                  const std::function<void(const std::string& folder)>& extra = {});

// Reads a bundle; InputError naming the file when one is missing or malformed.
Bundle read_bundle(const std::string& dir);

}  // namespace s3o
