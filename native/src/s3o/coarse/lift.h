// Lifting the canonical frame's 2D skeleton to a 3D skeleton (paper 3.2, "Generating
// Coarse 3D Skeleton and Mesh", after LASSIE / Hi-LASSIE): the skeleton is laid in the
// plane of the image, symmetric branches (similar length, radius, attachment, direction
// and colour, the colour statistics standing in for the paper's DINO features) are moved
// to opposite sides of the symmetry plane at the body's half-width, and every 2D edge
// becomes one bone with a radius from the distance transform.
//
// Every point is lifted onto the camera ray through its pixel at its depth (z), so the
// canonical frame's camera guess sees the lifted skeleton exactly on the 2D one.
//
// Canonical space (used by everything downstream):
// - units: the canonical frame's body length (its mask's width) is 1;
// - axes: x = image right, y = image up (image y points down), z toward the camera of the
//   canonical frame, so that (x, y, z) is right-handed;
// - origin: the middle of the root bone; z = 0 is the plane of symmetry.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "s3o/articulation/skeleton.h"
#include "s3o/skeleton2d/skeleton2d.h"

namespace s3o {

struct LiftOptions {
  // Mirror symmetric branches to z = +-half_width; false keeps all bones at z = 0.
  bool symmetry = true;
  // Symmetric branches sit at z = +-half_width * the root bone's radius (legs hang from
  // the sides of a round body, a little inside its outline).
  double half_width = 0.6;
  // Two branches are symmetric when their dissimilarity is below this. The dissimilarity
  // is the weighted sum of: distance of the attachment points over the body radius,
  // relative difference of lengths, of radii, 1 - cos of the angle between their
  // directions, and the Lab colour distance over colour_scale.
  double pair_threshold = 1.0;
  double weight_attachment = 1.0;
  double weight_length = 1.0;
  double weight_radius = 1.5;
  double weight_direction = 1.0;
  double weight_colour = 0.5;
  double colour_scale = 40.0;
  // Which branch of a pair is nearer the camera (lifted to +z, named .L). A view from a
  // little above a subject on the ground shows the far foot higher in the image than the
  // near one, and the far limb shorter (its top hidden behind the body, and smaller). With
  // near_by_image the two cues, each a fraction of the pair's mean length, are added:
  //     s = (tip_y_b - tip_y_a + length_b - length_a) / mean length
  // (image y down), and b is the near branch when s > 0; otherwise, and with it off, a
  // (the pair as found) is. On the rendered clips' canonical frames, checked by hand
  // against the true depths, the sum chose the near leg of every pair (the tips alone or
  // the lengths alone missed one each; the pair as found was mostly wrong).
  // Neither order is better on every clip (--near-legs-by-image; docs/BENCHMARKS.md,
  // reconstruction, measures both): the truly near leg in front makes creature-s1's shape
  // much better but dog's PCK-T lower. So the pipeline fits from both where they differ and
  // keeps the one that agrees better with the footage (pipeline/phases.h, lift_hypotheses).
  bool near_by_image = false;
  // Focal length of the canonical frame's camera guess, working pixels; 0 = the image's
  // long side (a field of view of about 53 degrees).
  double focal = 0;
  // Smallest bone radius, canonical units, so that thin limbs stay meshable.
  double min_radius = 0.01;
  // Spheres along a bone's profile are at most 4 * profile_step radii apart (fewer where
  // the radius changes, so that the round cones between them follow the silhouette).
  double profile_step = 1.0;

  void Check() const;  // throws InputError naming the setting at fault
};

// A branch: the chain of edges from a junction out to an endpoint.
struct Skeleton2DBranch {
  std::vector<int> edges;    // 2D edge indices, from the attachment out to the tip
  int attachment = -1;       // junction node
  int tip = -1;              // endpoint node
  Eigen::Vector2d base = Eigen::Vector2d::Zero();  // the attachment's position, pixels
  double length = 0;         // pixels
  double radius = 0;         // typical (median) distance to the background along it, pixels
  Eigen::Vector2d direction = Eigen::Vector2d::Zero();  // unit, attachment to tip
  Eigen::Vector2d tip_position = Eigen::Vector2d::Zero();  // the tip's position, pixels
  Eigen::Vector3d colour = Eigen::Vector3d::Zero();     // mean CIE Lab of its part pixels
};

struct SymmetricPair {
  int a = -1, b = -1;  // branch indices
  double dissimilarity = 0;
};

// The canonical frame's camera guess: camera = scale * R * canonical + t in OpenCV camera
// axes (x right, y down, z forward), then pixels = K * camera / camera.z (working pixels).
struct CameraGuess {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  double scale = 1;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  Eigen::Matrix4d canonical_to_camera() const;  // the similarity as a 4 x 4 matrix
  Eigen::Vector2d project(const Eigen::Vector3d& canonical) const;  // working pixels
};

struct LiftedSkeleton {
  Skeleton skeleton;                 // B bones, canonical space
  std::vector<int> bone_edge;        // B: the 2D edge of the canonical skeleton of each bone (-1: none)
  // B: the body around each bone as a chain of spheres along its medial axis (the medial
  // axis transform of the silhouette, lifted), rows (x, y, z, radius) in canonical units
  // from head to tail. Their union reprojects onto the canonical silhouette; the coarse
  // mesh is meshed from it. Bone::radius is the median radius of the bone's own stretch.
  std::vector<Eigen::MatrixX4d> profiles;
  std::vector<std::array<int, 2>> symmetric_bones;  // bone pairs mirrored across z = 0
  std::vector<Skeleton2DBranch> branches;           // of the canonical 2D skeleton
  std::vector<SymmetricPair> pairs;                 // symmetric branches
  // Pairs that near_by_image orders the other way round from how they were found (counted
  // with it on or off): 0 when both orders lift the same skeleton.
  int pairs_reversed_by_image = 0;
  double pixels_per_unit = 1;        // working pixels of one canonical unit at z = 0
  Eigen::Vector2d origin_pixel = Eigen::Vector2d::Zero();  // where the origin is seen
  CameraGuess camera;                // canonical frame's camera guess
};

// The branches of `skeleton` (none for a blob or a single path). When `frame` (CV_8UC3
// BGR) and `labels` (part_labels of the same skeleton) are given, each branch gets the
// mean colour of its part pixels.
std::vector<Skeleton2DBranch> skeleton_branches(const Skeleton2D& skeleton,
                                                const cv::Mat& frame = cv::Mat(),
                                                const cv::Mat& labels = cv::Mat());

// Symmetric pairs among `branches`, greedily from the most similar; each branch is in at
// most one pair. `body_radius` scales the attachment distance.
std::vector<SymmetricPair> find_symmetric_pairs(const std::vector<Skeleton2DBranch>& branches,
                                                double body_radius, const LiftOptions& options = {});

// Orders every pair of `pairs` (indices into `branches`) so that its branch `a` is the one
// nearer the camera by LiftOptions::near_by_image (unchanged with it off). Returns how many
// pairs it reversed.
int order_pairs_by_depth(const std::vector<Skeleton2DBranch>& branches, std::vector<SymmetricPair>* pairs,
                         const LiftOptions& options = {});

// Lifts the canonical frame's 2D skeleton. `frame` (CV_8UC3, may be empty: no colour)
// and `mask` (CV_8UC1) are that frame's, at the skeleton's image size. The root is the
// thickest edge between two non-endpoints (the trunk), or the thickest edge of a
// skeleton without any; a blob becomes one short root bone.
LiftedSkeleton lift_skeleton(const Skeleton2D& skeleton, const cv::Mat& frame, const cv::Mat& mask,
                             const LiftOptions& options = {});

}  // namespace s3o
