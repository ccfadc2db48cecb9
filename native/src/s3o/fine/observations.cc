#include "s3o/fine/observations.h"

#include <algorithm>
#include <string>

#include <opencv2/core/utility.hpp>

#include "s3o/core/error.h"
#include "s3o/energies/texture.h"

namespace s3o {

FrameObservation observe_mask(const cv::Mat& mask, double min_mask_fraction) {
  FrameObservation o;
  if (mask.empty()) return o;
  if (mask.type() != CV_8UC1) throw InputError("a mask must be a single-channel 8-bit image");
  o.mask = mask;
  o.area = cv::countNonZero(mask);
  const double pixels = static_cast<double>(mask.total());
  o.usable = o.area > 0 && o.area >= min_mask_fraction * pixels && o.area >= 16;
  if (o.usable) o.field = std::make_shared<const DistanceField>(mask);
  return o;
}

Observations make_observations(const Footage& footage, const Flow& flow, double min_mask_fraction,
                               bool texture) {
  const int T = footage.num_frames();
  if (static_cast<int>(footage.masks.size()) != T)
    throw InputError("the footage has " + std::to_string(T) + " frames but " +
                     std::to_string(footage.masks.size()) + " masks");
  Observations obs;
  obs.size = footage.working_size;
  if (T > 0 && !footage.masks[0].empty()) obs.size = footage.masks[0].size();
  obs.frames.resize(T);
  for (int t = 0; t < T; ++t)
    if (!footage.masks[t].empty() && footage.masks[t].size() != obs.size)
      throw InputError("the mask of frame " + std::to_string(t) + " has another size than the first");
  if (texture)  // checked here: the loop below runs on OpenCV's threads
    for (int t = 0; t < std::min(T, static_cast<int>(footage.frames.size())); ++t)
      if (!footage.frames[t].empty() &&
          (footage.frames[t].size() != obs.size || footage.frames[t].type() != CV_8UC3))
        throw InputError("frame " + std::to_string(t) + " is not a colour image the size of its mask");
  cv::parallel_for_(cv::Range(0, T), [&](const cv::Range& range) {
    for (int t = range.start; t < range.end; ++t) {
      obs.frames[t] = observe_mask(footage.masks[t], min_mask_fraction);
      if (texture && t < static_cast<int>(footage.frames.size()) && !footage.frames[t].empty())
        obs.frames[t].texture = std::make_shared<const cv::Mat>(texture_image(footage.frames[t], kTextureBlur));
    }
  });
  const int P = static_cast<int>(flow.forward.size());
  if (P == 0) return obs;
  if (P != T - 1 || static_cast<int>(flow.backward.size()) != P)
    throw InputError("the flow has " + std::to_string(P) + " pairs for " + std::to_string(T) +
                     " frames");
  obs.pairs.resize(P);
  for (int t = 0; t < P; ++t) {
    const cv::Mat& f = flow.forward[t];
    const cv::Mat& b = flow.backward[t];
    if (f.type() != CV_32FC2 || b.type() != CV_32FC2 || f.size() != obs.size || b.size() != obs.size)
      throw InputError("the flow of frame " + std::to_string(t) +
                       " must be two-channel float at the working resolution");
    PairObservation& p = obs.pairs[t];
    p.forward = std::make_shared<const cv::Mat>(f);
    p.backward = std::make_shared<const cv::Mat>(b);
    auto valid = [&](const std::vector<cv::Mat>& v) {
      if (t < static_cast<int>(v.size()) && !v[t].empty() && v[t].type() == CV_8UC1 &&
          v[t].size() == obs.size)
        return v[t];
      return cv::Mat(obs.size, CV_8UC1, cv::Scalar(255));  // no check given: trust all
    };
    p.forward_valid = valid(flow.forward_valid);
    p.backward_valid = valid(flow.backward_valid);
  }
  return obs;
}

}  // namespace s3o
