// The canonical frame (paper 3.2): the frame that shows the subject in a standard pose,
// a side view, found as the frame whose 2D skeleton has the largest horizontal-to-
// vertical extent ratio. Frames whose ratio is close to the best are told apart by the
// quality of their skeleton.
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
  // A skeleton's quality counts its endpoints up to this many (four legs, head and tail),
  // since more visible limbs make a better start, while more than a quadruped's six are
  // ears, a rider or noise rather than information.
  int max_endpoints = 6;
  // Skip frames whose mask touches the image border (a cut-off subject) unless every
  // frame does.
  bool avoid_border = true;

  void Check() const;  // throws InputError naming the setting at fault
};

struct CanonicalFrameChoice {
  int frame = -1;
  std::vector<double> ratios;  // T: extent ratio of each frame's skeleton
  std::vector<int> candidates;  // the frames that were close enough to the best ratio
  std::string reason;          // one sentence for the log
};

// Chooses the canonical frame among `skeletons` (one per frame). Deterministic: among
// equals the earliest frame wins. Throws InputError when there are no frames or when
// options.frame is out of range.
CanonicalFrameChoice choose_canonical_frame(const std::vector<Skeleton2D>& skeletons,
                                            const CanonicalFrameOptions& options = {});

}  // namespace s3o
