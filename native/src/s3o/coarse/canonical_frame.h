// The canonical frame (paper 3.2): the frame that shows the subject in a standard pose,
// a side view, found as the frame whose 2D skeleton has the largest horizontal-to-
// vertical extent ratio. Frames whose ratio is close to the best are told apart by the
// quality of their skeleton. The ratio is smoothed over time first: the stride swings a
// frame's ratio by more than a turn of 15 degrees does (cos 15 = 0.97), while the view
// turns slowly, so the peak of the smoothed ratio is nearer the true side view; the frames
// near that peak (or near each of two or more peaks of about the same height) then compete
// by their own ratio and skeleton. When the chosen frame's
// lift pairs no limbs, the candidate whose lift pairs the most is lifted instead
// (most_paired_frame; the lifting itself is in coarse/coarse_shape.cc).
#pragma once

#include <string>
#include <vector>

#include "s3o/skeleton2d/skeleton2d.h"

namespace s3o {

struct CanonicalFrameOptions {
  // The user's choice of frame (0-based); -1 chooses automatically.
  int frame = -1;
  // Frames whose extent ratio is within this fraction of the best ratio are all side
  // views; among them the one with the best skeleton wins.
  double ratio_tolerance = 0.25;
  // Standard deviation, in frames, of the Gaussian the ratios are smoothed over time with
  // (about a third of a stride at 24 fps); the candidates are the frames within this many
  // of the smoothed peak. 0: every frame, by its own ratio, as the paper does.
  double smoothing = 6;
  // A clip may show two side views (a horse before and during its jump). Where the
  // smoothed ratio peaks more than once within this fraction of its highest, which peak is
  // the higher is noise: horsejump-high's approach and jump trade places with the working
  // size (docs/BENCHMARKS.md, canonical-sizes). The frames near every such peak then compete,
  // so that the skeletons, not the noise, decide.
  double peak_tolerance = 0.02;
  // A skeleton's quality counts its endpoints up to this many (four legs, head and tail),
  // since more visible limbs make a better start, while more than a quadruped's six are
  // ears, a rider or noise rather than information.
  int max_endpoints = 6;
  // Skip frames whose mask touches the image border (a cut-off subject) unless every
  // frame does.
  bool avoid_border = true;
  // When the chosen frame's lift pairs no limbs (a person whose legs point different ways
  // in a scissor pose), lift the candidate (a side view near the peak) that pairs the
  // most instead: without pairs every bone lies in one plane, and symmetry and the
  // limb-swap hypotheses have nothing to work on. Only then: where the chosen frame has
  // a pair, it stays (choosing by pairs first measured worse on dog, horsejump-high and
  // creature-s1). And only among the candidates: a frame that is not a side view lifts
  // the legs to the wrong depths whatever it pairs (dog from our masks: frame 59 pairs
  // nothing; lifting it scores PCK-T 65.9, lifting frame 2, a view from behind that
  // pairs two, 58.7 at 59af3b1; breakdance, the other way, 14.3 from side view 50 against 17.0 from
  // frame 72 over three mesh sizes, but mIoU 0.799 against 0.778: docs/BENCHMARKS.md).
  // When no candidate pairs, the chosen frame stays.
  bool paired_fallback = true;

  void Check() const;  // throws InputError naming the setting at fault
};

struct CanonicalFrameChoice {
  int frame = -1;
  std::vector<double> ratios;  // T: extent ratio of each frame's skeleton
  std::vector<double> smoothed;  // T: the ratios smoothed over time (over the frames considered)
  std::vector<int> peaks;        // the peaks of `smoothed` the candidates are near, in frame order
  std::vector<int> candidates;  // the frames that were close enough to the best ratio (also
                                // when the user chose the frame: the side views one may try)
  std::string reason;          // one sentence for the log
};

// Chooses the canonical frame among `skeletons` (one per frame). Deterministic: among
// equals the earliest frame wins. Throws InputError when there are no frames or when
// options.frame is out of range.
CanonicalFrameChoice choose_canonical_frame(const std::vector<Skeleton2D>& skeletons,
                                            const CanonicalFrameOptions& options = {});

// The fallback frame (CanonicalFrameOptions::paired_fallback): `pairs` (T) holds the
// symmetric pairs of each frame's lift, -1 for a frame not lifted. The candidate of
// `choice` (choice.candidates) with the most pairs; among equals the larger extent ratio
// (choice.ratios, T), then the earlier frame. -1 when no candidate has a pair.
int most_paired_frame(const std::vector<int>& pairs, const CanonicalFrameChoice& choice);

}  // namespace s3o
