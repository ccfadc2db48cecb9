#include "s3o/coarse/canonical_frame.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "s3o/core/error.h"

namespace s3o {

void CanonicalFrameOptions::Check() const {
  require(frame >= -1, "canonical.frame must be a frame index (from 0) or -1 for automatic");
  require(std::isfinite(ratio_tolerance) && ratio_tolerance >= 0 && ratio_tolerance < 1,
          "canonical.ratio_tolerance must be at least 0 and below 1");
  require(std::isfinite(smoothing) && smoothing >= 0 && smoothing <= 1000,
          "canonical.smoothing must be between 0 and 1000 frames");
  require(std::isfinite(peak_tolerance) && peak_tolerance >= 0 && peak_tolerance < 1,
          "canonical.peak_tolerance must be at least 0 and below 1");
  require(max_endpoints >= 0 && max_endpoints <= 1000,
          "canonical.max_endpoints must be between 0 and 1000");
}

CanonicalFrameChoice choose_canonical_frame(const std::vector<Skeleton2D>& skeletons,
                                            const CanonicalFrameOptions& options) {
  options.Check();
  const int T = static_cast<int>(skeletons.size());
  if (T == 0) throw InputError("there are no frames to choose a canonical frame from");
  CanonicalFrameChoice choice;
  choice.ratios.resize(T);
  for (int t = 0; t < T; ++t) choice.ratios[t] = skeletons[t].extent_ratio();
  if (options.frame >= T)
    throw InputError("canonical.frame is " + std::to_string(options.frame) + " but the footage has " +
                     std::to_string(T) + " frames (0 to " + std::to_string(T - 1) + ")");
  std::vector<int> pool;
  for (int t = 0; t < T; ++t)
    if (!options.avoid_border || !skeletons[t].touches_border) pool.push_back(t);
  const bool all_border = pool.empty();
  if (all_border)
    for (int t = 0; t < T; ++t) pool.push_back(t);
  // Gaussian smoothing over the pool only: a cut-off subject's ratio says nothing of the view.
  choice.smoothed = choice.ratios;
  if (options.smoothing > 0) {
    const int reach = static_cast<int>(std::ceil(3 * options.smoothing));
    for (int t : pool) {
      double sum = 0, wsum = 0;
      for (int u : pool) {
        if (std::abs(u - t) > reach) continue;
        const double d = (u - t) / options.smoothing;
        const double w = std::exp(-0.5 * d * d);
        sum += w * choice.ratios[u];
        wsum += w;
      }
      choice.smoothed[t] = wsum > 0 ? sum / wsum : choice.ratios[t];  // wsum >= 1 (u = t)
    }
  }
  // The side view is near the peak of the smoothed ratio: the candidates are the frames
  // within `smoothing` frames of it whose own ratio is close to the best there (each
  // frame's own skeleton is what gets lifted, so its own ratio and quality decide). Other
  // local peaks within peak_tolerance of the highest count as well.
  int peak = pool.front();
  for (int t : pool)
    if (choice.smoothed[t] > choice.smoothed[peak]) peak = t;
  const int P = static_cast<int>(pool.size());
  for (int i = 0; i < P; ++i) {
    const double s = choice.smoothed[pool[i]];
    const bool local = (i == 0 || s >= choice.smoothed[pool[i - 1]]) &&
                       (i == P - 1 || s > choice.smoothed[pool[i + 1]]);  // a plateau's last frame
    if (pool[i] == peak ||
        (options.smoothing > 0 && local && s >= (1 - options.peak_tolerance) * choice.smoothed[peak]))
      choice.peaks.push_back(pool[i]);
  }
  std::vector<int> window;
  for (int t : pool) {
    bool near = options.smoothing <= 0;
    for (int p : choice.peaks) near = near || std::abs(t - p) <= options.smoothing;
    if (near) window.push_back(t);
  }
  double best_ratio = 0;
  for (int t : window) best_ratio = std::max(best_ratio, choice.ratios[t]);
  for (int t : window)
    if (choice.ratios[t] >= (1 - options.ratio_tolerance) * best_ratio) choice.candidates.push_back(t);
  // Quality first (endpoints up to the cap), then the paper's ratio, then the earliest.
  int chosen = choice.candidates.front();
  auto quality = [&](int t) { return std::min(skeletons[t].num_endpoints(), options.max_endpoints); };
  for (int t : choice.candidates) {
    if (quality(t) > quality(chosen) ||
        (quality(t) == quality(chosen) && choice.ratios[t] > choice.ratios[chosen]))
      chosen = t;
  }
  if (options.frame >= 0) {
    // The user's frame; the side views stay the candidates, the other frames one may try.
    choice.frame = options.frame;
    choice.reason = "frame " + std::to_string(options.frame) + " was chosen by the user";
    return choice;
  }
  choice.frame = chosen;
  std::string peaks_text = choice.peaks.size() == 1 ? "frame " : "frames ";
  for (size_t i = 0; i < choice.peaks.size(); ++i)
    peaks_text += (i == 0 ? "" : i + 1 == choice.peaks.size() ? " and " : ", ") + std::to_string(choice.peaks[i]);
  char text[160];
  std::snprintf(text, sizeof text, "frame %d: extent ratio %.2f (best %.2f), %d endpoints, among %d side views near ",
                chosen, choice.ratios[chosen], best_ratio, skeletons[chosen].num_endpoints(),
                static_cast<int>(choice.candidates.size()));
  choice.reason = text + peaks_text + (all_border ? " (every frame touches the border)" : "");
  return choice;
}

int most_paired_frame(const std::vector<int>& pairs, const CanonicalFrameChoice& choice) {
  if (pairs.size() != choice.ratios.size())
    throw Error("most_paired_frame: " + std::to_string(pairs.size()) + " pair counts for " +
                std::to_string(choice.ratios.size()) + " frames");
  int best = -1;
  for (int t : choice.candidates) {
    if (t < 0 || t >= static_cast<int>(pairs.size()))
      throw Error("most_paired_frame: candidate " + std::to_string(t) + " is not one of the " +
                  std::to_string(pairs.size()) + " frames");
    if (pairs[t] <= 0) continue;
    if (best < 0 || pairs[t] > pairs[best] ||
        (pairs[t] == pairs[best] && (choice.ratios[t] > choice.ratios[best] ||
                                     (choice.ratios[t] == choice.ratios[best] && t < best))))
      best = t;
  }
  return best;
}

}  // namespace s3o
