// Tracking: the initialisation of the motion before the joint solve (issue 5, "propagate
// frame by frame outwards"). The frames [first, last] have poses (the canonical frame, or
// the coarse fit's window); every other frame starts from its neighbour towards that
// window, shifted by the median flow of the neighbour's visible vertices, and solves its
// root and bones (the shape and the camera held) against its own silhouette and the flow
// from its neighbour, with the rigidity and smoothness terms tying it to the frames
// before. Where the frame is ambiguous, pose hypotheses (fine/hypotheses.h) are solved
// briefly and the best kept; where it is still poorly fitted, the poses of tracked frames
// with similar silhouettes are tried as well (fine/pose_retrieval.h).
#pragma once

#include <memory>

#include "s3o/fine/energy_solve.h"
#include "s3o/fine/hypotheses.h"
#include "s3o/fine/pose_retrieval.h"
#include "s3o/render/ray_scene.h"

namespace s3o {

// Pose retrieval (fine/pose_retrieval.h) in the tracking.
struct RetrievalOptions {
  int candidates = 3;      // poses tried per frame; 0 turns retrieval off
  // Tried where a tracked frame's silhouette IoU is still below this. Higher, frames that
  // fitted well enough took a pose from elsewhere in the clip whose silhouette fitted
  // better but whose correspondence was wrong (the dog lost keypoints).
  double below_iou = 0.8;
  double margin = 0.5;     // kept when frame_agreement's score is lower by this
  int exclude_within = 2;  // the frames this near are the tracking's own start
  void Check() const;      // throws InputError naming the setting
};

struct TrackingOptions {
  int rounds = 3;           // ICP rounds per frame
  int iterations = 8;       // Levenberg-Marquardt iterations per round
  bool bones = true;        // false: the root only (the coarse phase's per-frame poses)
  bool flow = true;         // flow terms from the neighbour
  bool flow_shift = true;   // start from the neighbour shifted by the median flow
  bool hypotheses = true;
  HypothesisOptions hypothesis;
  int hypothesis_rounds = 1;  // rounds each hypothesis is solved before they are compared
  RetrievalOptions retrieval;
  EnergyOptions energy;
  int threads = 1;
  void Check() const;  // throws InputError naming the setting
};

struct TrackingReport {
  int frames = 0;               // frames tracked
  int hypotheses_tried = 0;     // frames where hypotheses were compared
  int hypotheses_taken = 0;     // frames where another hypothesis won
  int retrievals_tried = 0;     // frames where retrieved poses were compared
  int retrievals_taken = 0;     // frames that kept a retrieved pose
};

// Tracks the frames outside [first, last] (0 <= first <= last < T) outwards from it:
// last + 1 ... T - 1, then first - 1 ... 0; a frame may take a retrieved pose from the
// frames known by then. Progress between begin and end of `clock`'s
// phase (clock may be null). Throws Cancelled when cancelled.
TrackingReport track_frames(FitState& state, const Observations& observations, int first, int last,
                            const TrackingOptions& options, ProgressClock* clock = nullptr,
                            double begin = 0, double end = 1,
                            const std::shared_ptr<const RayDevice>& device = nullptr);

// Tracks one frame: from its current pose (the caller's start), `rounds` rounds of
// solve_frame, with the hypotheses compared after the first hypothesis_rounds when the
// frame is ambiguous. Adds to `report`.
void track_frame(FitState& state, const Observations& observations, int t, int from,
                 const TrackingOptions& options, TrackingReport* report, ProgressClock* clock = nullptr,
                 const std::shared_ptr<const RayDevice>& device = nullptr);

// Pose retrieval for frame t, tracked from `from`: when its IoU is below
// options.retrieval.below_iou, the poses of the most similar known frames (`shapes`: every
// frame's silhouette_shape; `known`: T flags) are moved to its silhouette, solved for
// options.rounds rounds each, and the best kept if it beats the tracked pose by the margin.
// Adds to `report`; returns whether a retrieved pose was kept.
bool retrieve_frame(FitState& state, const Observations& observations, int t, int from,
                    const std::vector<SilhouetteShape>& shapes, const std::vector<uint8_t>& known,
                    const TrackingOptions& options, TrackingReport* report, ProgressClock* clock = nullptr,
                    const std::shared_ptr<const RayDevice>& device = nullptr);

// Solves the pose of frame t alone against its observations, its neighbour `from`
// (held, with flow between them) and the frame beyond it (held, for the smoothness).
SolveReport solve_frame(FitState& state, const Observations& observations, int t, int from,
                        const TrackingOptions& options, int rounds, ProgressClock* clock = nullptr,
                        const std::shared_ptr<const RayDevice>& device = nullptr);

// The translation that moves frame `from`'s visible vertices by the median flow towards
// frame t (camera space, at each vertex's depth), or zero without flow.
Eigen::Vector3d flow_shift(const FitState& state, const Observations& observations, int t, int from,
                           const std::shared_ptr<const RayDevice>& device = nullptr);

}  // namespace s3o
