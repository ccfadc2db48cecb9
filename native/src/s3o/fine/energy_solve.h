// One ICP-style solve of the reconstruction energy (paper appendix "Losses and
// Regularization", with the point terms of energies/): the posed model is rendered in
// every frame taking part, the silhouette correspondences (outline vertices, uncovered
// mask pixels), the visibility matrix and the flow vertices are found on that render, and
// one Ceres solve moves what the request lets move (the motion of chosen frames, the
// canonical shape, the focal length). The controllers (coarse fit, tracking, the joint
// solve) call it round after round, so that correspondences are re-found between solves.
//
// Terms (each weighted, so that they compare in pixels: canonical-unit terms are scaled
// by the pixels one canonical unit spans in the canonical frame):
// - silhouette outside (mesh -> mask) on outline vertices and on the centroids of faces
//   that project outside the mask (a web of skin between two legs); silhouette coverage (mask ->
//   mesh, point-to-line) on uncovered mask boundary pixels;
// - texture (energies/texture.h): visible coloured vertices inside the mask show their
//   colour, robust loss;
// - optical flow forward (t -> t + 1, vertices visible in t) and backward (t + 1 -> t,
//   visible in t + 1), on reliable pixels inside the mask, robust loss;
// - part silhouettes (coarse fit): a visible vertex dominated by bone b lies inside
//   part region b;
// - dynamic rigidity (eq. 3) between consecutive frames; temporal smoothness of the
//   motion (second order for every block, first order for the bones);
// - on the shape: Laplacian (of the shape, as the paper, or of its displacement from a
//   reference), symmetry (fine/shape_symmetry.h: about z = 0, limbs onto their mirror
//   partners), a weak displacement prior;
// - a prior on the focal length.
// Frames whose mask is not usable get no silhouette terms; vertices behind the camera get
// no residual; every division is guarded.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "s3o/articulation/kinematics.h"
#include "s3o/articulation/skeleton.h"
#include "s3o/articulation/skinning.h"
#include "s3o/articulation/vertex_posing.h"
#include "s3o/energies/robust_loss.h"
#include "s3o/fine/observations.h"
#include "s3o/fine/shape_symmetry.h"
#include "s3o/fine/solve_monitor.h"
#include "s3o/pipeline/model.h"
#include "s3o/render/camera.h"
#include "s3o/render/ray_scene.h"

namespace s3o {

// The parameters a fit moves, in the layout Ceres takes (every vertex and pose block at a
// stable address), and what is derived from the mesh and the skin.
struct FitState {
  RowMatrixX3d vertices;        // N x 3 canonical; vertex n's block is data() + 3 n
  RowMatrixX3d reference;       // N x 3, what the displacement terms compare with
  Eigen::MatrixXi faces;        // M x 3
  Skeleton skeleton;            // B bones
  std::vector<std::array<int, 2>> symmetric_bones;
  GaussianBones gaussians;      // B
  Eigen::MatrixXd weights;      // N x B
  std::vector<FramePose> poses;  // T; never resized while a solve holds their blocks
  double focal = 0;             // fx, working pixels (fy = aspect fx)
  double focal_prior = 0;       // the prior's centre
  PinholeCamera camera;         // size, principal point, aspect; fx, fy follow `focal`
  int canonical_frame = 0;

  // Derived by refresh() from faces, weights and the skeleton.
  std::vector<VertexPosing> posings;       // N
  Eigen::MatrixXi edges;                   // E x 2 mesh edges
  Eigen::VectorXd rigidity;                // E, R_ij of eq. 3
  std::vector<std::vector<int>> neighbors;  // N
  std::vector<int> dominant;               // N, the bone of largest weight
  RowMatrixX3d reference_laplacian;        // N x 3, L(reference)
  std::vector<AffineMap> symmetry_maps;    // B, fine/shape_symmetry.h
  std::vector<int> partner;                // B, the mirror partner of each bone

  // Each vertex's colour (N x 3, energies/texture.h's space) and whether it has one
  // (fine/vertex_colours.h); the texture term skips the state while their rows are not N.
  RowMatrixX3d colours;
  std::vector<uint8_t> coloured;

  int num_frames() const { return static_cast<int>(poses.size()); }
  int num_vertices() const { return static_cast<int>(vertices.rows()); }
  PinholeCamera current_camera() const;  // camera with fx = focal, fy = aspect focal
  Eigen::MatrixXd posed(int t) const;    // N x 3 camera space of frame t
  // Pixels one canonical unit spans at the canonical frame's root depth (>= 1e-9).
  double pixels_per_unit() const;
  // Rebuilds the derived members (after the mesh, the weights or the skeleton changed);
  // lambda: the rigidity's stabiliser (eq. 3).
  void refresh(double rigidity_lambda = 0.1);
};

// The state of a model (refreshed; reference = the model's vertices, focal prior = its
// focal length) and back. Throws Error for an inconsistent model.
FitState make_fit_state(const ArticulatedModel& model, double rigidity_lambda = 0.1);
void store_fit_state(const FitState& state, ArticulatedModel* model);

// The posed model of one frame as the solve sees it.
struct FrameRender {
  Eigen::MatrixXd posed;          // N x 3 camera space
  Eigen::MatrixXd uv;             // N x 2 (-1, -1 behind the camera)
  std::vector<uint8_t> in_front;  // N
  cv::Mat silhouette;             // CV_8UC1 0 / 255
  std::vector<int> outline;       // outline vertices
  std::vector<uint8_t> visible;   // N, the visibility matrix; empty unless asked for
};

FrameRender render_frame(const FitState& state, int t, bool visibility,
                         const std::shared_ptr<const RayDevice>& device = nullptr);

// |a and b| / |a or b| of two masks (nonzero = inside); 1 when both are empty.
double silhouette_iou(const cv::Mat& a, const cv::Mat& b);

// The part silhouettes of one frame: a distance field per bone (null: the bone has no
// part region there).
struct PartObservation {
  int frame = -1;
  std::vector<std::shared_ptr<const DistanceField>> fields;  // B
};

// labels: CV_32SC1 (0 background, other values part ids) of frame `frame`; bone_part: B
// entries, the part id of each bone (<= 0: none). Parts smaller than min_pixels are left
// out. Throws InputError for a labels image of another type.
PartObservation make_part_observation(const cv::Mat& labels, const std::vector<int>& bone_part,
                                      int frame, int min_pixels = 20);

struct EnergyOptions {
  // Data terms (pixels).
  double outside = 1.0;
  double outside_faces = 1.0;         // the outside pull on faces' centroids (0: vertices only)
  double outside_face_margin = 1.0;   // pixels outside the mask before a face is pulled
  double coverage = 1.0;
  double coverage_tangent = 0.1;
  double flow = 2.0;
  double part = 0.5;
  bool flow_inside_mask_only = true;  // flow residuals only where the vertex projects inside the mask
  // Texture: pixels per unit of colour difference (energies/texture.h's space, where red
  // against grey is about 0.5); 0 leaves it out. It needs the observations' texture
  // images and the state's colours. The fine phase sets it for the joint solve only
  // (FineOptions::default_energy): in the frame-by-frame tracking, where a frame is fitted
  // alone from its neighbour, colours taken from the canonical frame's pose pulled the
  // limbs off their silhouettes (measured in issue 5's note of 2026-12-18).
  double texture = 0.0;
  // Regularisers (per canonical unit, scaled to pixels; per radian for rotations).
  double rigidity = 0.5;
  double rigidity_lambda = 0.1;
  double laplacian = 0.5;
  bool laplacian_of_displacement = false;  // false: the paper's L_shape on the shape itself
  double symmetry = 0.5;
  double symmetry_max_distance = 0.05;  // fraction of the mesh's extent
  double displacement = 0.0;
  double smooth_translation = 2.0;  // acceleration of the root translation
  double smooth_rotation = 20.0;    // acceleration of every rotation (pixels per radian)
  double bone_velocity = 2.0;       // velocity of the bone rotations (pixels per radian)
  // The rest prior: each bone's rotation from the canonical pose (pixels per radian). It
  // holds a limb where the footage does not see it move, a leg turning towards the camera.
  // The CLI's --rest-prior sets it for the joint solve (FineOptions::energy) only; the
  // frame-by-frame tracking's stays 0, since there it held the legs from their silhouettes
  // (at 10, creature-s2 PCK-T 80.4 -> 76.0 at --threads 1). Off by default, as it trades
  // the fit for steadier limbs (docs/BENCHMARKS.md, at 4 and without the limb-plane prior:
  // F@2% horse-gallop 52.4 -> 59.5, PCK-T dog 77.5 -> 74.6, creature-s2 81.2 -> 80.5).
  double rest_prior = 0.0;
  // The limb-plane prior: each mirrored bone (FitState::symmetric_bones; a section the
  // M-step added on one side only has no partner and is left free) bends freely in the
  // body's plane of symmetry, z = 0 in canonical space, and its rotation out of it
  // (abduction and twist, which a side view hardly sees) costs limb_plane pixels per
  // radian. Without it the rendered creature's legs splayed and crossed in depth while
  // their silhouettes fitted. Set for the joint solve (FineOptions::default_energy;
  // docs/BENCHMARKS.md's no-limb-plane section); the tracking's stays 0: there, where a
  // frame is fitted alone from its neighbour, it cost the fit (issue 6's note of 2026-12-18).
  double limb_plane = 0.0;
  // The midline-plane prior: the same for the bones on the plane of symmetry, the ones
  // without a mirror (spine, neck, head, tail; not the root). Off by default: at 15 it
  // improves horse-gallop's shape (F@2% 49.7 -> 64.8) but costs most clips' keypoints, a
  // dancer's and a dog's spine and head turning out of the plane (docs/BENCHMARKS.md,
  // midline-plane section). Joint solve only, as limb_plane.
  double midline_plane = 0.0;
  double focal_prior = 100.0;       // residual weight * relative focal change
  LossOptions silhouette_loss{"huber", 8.0};
  LossOptions flow_loss{"cauchy", 2.0};
  LossOptions rigidity_loss{"soft_l1", 1.0};
  LossOptions texture_loss{"cauchy", 2.0};
  // Subsampling (every k-th item; the offset turns with the frame and the round).
  int outside_stride = 1;
  int outside_face_stride = 1;
  int coverage_stride = 2;
  int flow_stride = 3;
  int rigidity_stride = 6;
  int part_stride = 2;
  int texture_stride = 3;
  int shape_stride = 1;  // Laplacian, symmetry, displacement

  void Check() const;  // throws InputError naming the setting
};

enum class FrameMotion : uint8_t { kFixed = 0, kRoot = 1, kFull = 2 };

struct SolveRequest {
  std::vector<int> frames;          // frames whose terms enter (ascending, distinct)
  std::vector<FrameMotion> motion;  // T entries (or empty: all kFull)
  // T entries (or empty: all 1): a factor on the silhouette, part and flow terms of each
  // frame (a pair's flow takes the smaller of its two frames').
  std::vector<double> frame_weight;
  bool move_shape = false;
  bool move_focal = false;
  bool flow = true;                 // flow terms between consecutive requested frames
  bool rigidity = true;
  bool smoothness = true;
  const PartObservation* parts = nullptr;
  int offset = 0;                   // subsampling offset (e.g. the round)
  int max_iterations = 10;
  int threads = 1;
};

struct SolveReport {
  double initial_cost = 0, final_cost = 0;
  int residual_blocks = 0;
  int iterations = 0;
  bool solved = false;  // false when there was nothing to solve
  // Wall time of the renders and correspondences, of building the problem, of Ceres.
  double render_seconds = 0, build_seconds = 0, solve_seconds = 0;
};

// One solve (see the top of the file). `clock` (may be null) gets progress between begin
// and end and aborts the solve on cancel (then Cancelled is thrown). Throws InputError for
// a request that does not fit the state.
SolveReport solve_energy(FitState& state, const Observations& observations,
                         const EnergyOptions& options, const SolveRequest& request,
                         ProgressClock* clock = nullptr, double begin = 0, double end = 1,
                         const std::shared_ptr<const RayDevice>& device = nullptr);

}  // namespace s3o
