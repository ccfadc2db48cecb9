// Tracking: the initialisation of the motion before the joint solve (issue 5, "propagate
// frame by frame outwards"). The frames [first, last] have poses (the canonical frame, or
// the coarse fit's window); every other frame starts from its neighbour towards that
// window, shifted by the median flow of the neighbour's visible vertices, and solves its
// root and bones (the shape and the camera held) against its own silhouette and the flow
// from its neighbour, with the rigidity and smoothness terms tying it to the frames
// before. Where the frame is ambiguous, pose hypotheses (fine/hypotheses.h) are solved
// briefly and the best kept.
#pragma once

#include <memory>

#include "s3o/fine/energy_solve.h"
#include "s3o/fine/hypotheses.h"
#include "s3o/render/ray_scene.h"

namespace s3o {

struct TrackingOptions {
  int rounds = 3;           // ICP rounds per frame
  int iterations = 8;       // Levenberg-Marquardt iterations per round
  bool bones = true;        // false: the root only (the coarse phase's per-frame poses)
  bool flow = true;         // flow terms from the neighbour
  bool flow_shift = true;   // start from the neighbour shifted by the median flow
  bool hypotheses = true;
  HypothesisOptions hypothesis;
  int hypothesis_rounds = 1;  // rounds each hypothesis is solved before they are compared
  EnergyOptions energy;
  int threads = 1;
  void Check() const;  // throws InputError naming the setting
};

struct TrackingReport {
  int frames = 0;               // frames tracked
  int hypotheses_tried = 0;     // frames where hypotheses were compared
  int hypotheses_taken = 0;     // frames where another hypothesis won
};

// Tracks the frames outside [first, last] (0 <= first <= last < T) outwards from it:
// last + 1 ... T - 1, then first - 1 ... 0. Progress between begin and end of `clock`'s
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
