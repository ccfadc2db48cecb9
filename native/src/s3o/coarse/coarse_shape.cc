#include "s3o/coarse/coarse_shape.h"

#include <chrono>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"

namespace s3o {

void CoarseOptions::Check() const {
  skeleton2d.Check();
  canonical.Check();
  lift.Check();
  mesh.Check();
}

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string frame_label(const Footage& footage, int t) {
  std::string s = "frame " + std::to_string(t);
  if (t < static_cast<int>(footage.frame_names.size())) s += " (" + footage.frame_names[t] + ")";
  return s;
}

}  // namespace

cv::Mat bone_part_labels(const cv::Mat& mask, const Skeleton2D& canonical_skeleton,
                         const LiftedSkeleton& lifted) {
  const cv::Mat edges = part_labels(mask, canonical_skeleton);
  const int E = static_cast<int>(canonical_skeleton.edges.size());
  std::vector<int> lut(E + 1, 0);
  for (int b = 0; b < static_cast<int>(lifted.bone_edge.size()); ++b) {
    const int e = lifted.bone_edge[b];
    if (e >= 0 && e < E) lut[e + 1] = b + 1;
  }
  cv::Mat out = cv::Mat::zeros(edges.size(), CV_32SC1);
  for (int y = 0; y < edges.rows; ++y) {
    const int* in = edges.ptr<int>(y);
    int* o = out.ptr<int>(y);
    for (int x = 0; x < edges.cols; ++x)
      if (in[x] > 0) o[x] = E == 0 ? 1 : (in[x] <= E ? lut[in[x]] : 0);
  }
  return out;
}

CoarseShape build_coarse_shape(const Footage& footage, const CoarseOptions& options, const Progress& progress) {
  options.Check();
  const int T = footage.num_frames();
  if (T == 0) throw InputError("the footage has no frames");
  if (static_cast<int>(footage.masks.size()) != T)
    throw InputError("the footage has " + std::to_string(T) + " frames but " +
                     std::to_string(footage.masks.size()) + " masks");
  CoarseShape out;
  progress.report("coarse", 0.0, "2D skeletons of the masks");

  // 1. 2D skeletons of all frames.
  auto t0 = std::chrono::steady_clock::now();
  out.skeletons2d.resize(T);
  auto last_report = std::chrono::steady_clock::now();
  for (int t = 0; t < T; ++t) {
    const cv::Mat& mask = footage.masks[t];
    if (mask.empty() || mask.type() != CV_8UC1)
      throw InputError(frame_label(footage, t) + ": the mask must be a single-channel 8-bit image");
    if (!footage.frames[t].empty() && footage.frames[t].size() != mask.size())
      throw InputError(frame_label(footage, t) + ": the mask and the frame have different sizes");
    try {
      out.skeletons2d[t] = skeleton2d(mask, options.skeleton2d);
    } catch (const InputError& e) {
      throw InputError(frame_label(footage, t) + ": " + e.what());
    }
    if (seconds_since(last_report) > 0.25 || t + 1 == T) {
      progress.report("coarse", 0.3 * (t + 1) / T, "2D skeleton of frame " + std::to_string(t + 1) + " of " + std::to_string(T));
      last_report = std::chrono::steady_clock::now();
    }
  }
  out.seconds["skeleton2d"] = seconds_since(t0);

  // 2. The canonical frame.
  t0 = std::chrono::steady_clock::now();
  out.canonical = choose_canonical_frame(out.skeletons2d, options.canonical);
  out.canonical_frame = out.canonical.frame;
  out.seconds["canonical"] = seconds_since(t0);
  progress.report("coarse", 0.32, "canonical " + out.canonical.reason);

  // 3. Lift to 3D.
  t0 = std::chrono::steady_clock::now();
  const int c = out.canonical_frame;
  const cv::Mat& frame = footage.frames[c];
  const cv::Mat& mask = footage.masks[c];
  out.lifted = lift_skeleton(out.skeletons2d[c], frame.type() == CV_8UC3 ? frame : cv::Mat(), mask, options.lift);
  if (options.canonical.paired_fallback && options.canonical.frame < 0 && options.lift.symmetry &&
      out.lifted.pairs.empty()) {
    // The other candidates (side views near the peak), lifted for their pairs.
    std::vector<int> pairs(T, -1);
    for (int t : out.canonical.candidates) {
      if (t == c) continue;
      const cv::Mat& ft = footage.frames[t];
      try {
        pairs[t] = static_cast<int>(
            lift_skeleton(out.skeletons2d[t], ft.type() == CV_8UC3 ? ft : cv::Mat(), footage.masks[t], options.lift)
                .pairs.size());
      } catch (const InputError&) {
        // An empty mask has nothing to lift: not a candidate.
      }
      progress.check();
    }
    const int f = most_paired_frame(pairs, out.canonical);
    if (f >= 0) {
      out.canonical.reason += "; it pairs no limbs, frame " + std::to_string(f) + " pairs " +
                              std::to_string(pairs[f]) + " and was taken instead";
      out.canonical.frame = out.canonical_frame = f;
      const cv::Mat& ff = footage.frames[f];
      out.lifted = lift_skeleton(out.skeletons2d[f], ff.type() == CV_8UC3 ? ff : cv::Mat(), footage.masks[f],
                                 options.lift);
    } else {
      out.canonical.reason += "; it pairs no limbs, nor does any other side view near it, so it stays";
    }
  }
  out.canonical_parts =
      bone_part_labels(footage.masks[out.canonical_frame], out.skeletons2d[out.canonical_frame], out.lifted);
  out.capsules = bone_capsules(out.lifted);
  out.seconds["lift"] = seconds_since(t0);
  progress.report("coarse", 0.35, "3D skeleton of " + std::to_string(out.lifted.skeleton.size()) + " bones");

  // 4. The coarse mesh.
  t0 = std::chrono::steady_clock::now();
  coarse_mesh(out.capsules, options.mesh, out.V, out.F, progress.sub(0.35, 1.0));
  out.seconds["mesh"] = seconds_since(t0);
  return out;
}

cv::Mat draw_coarse_overlay(const cv::Mat& frame, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                            const LiftedSkeleton& lifted, const CameraGuess& camera) {
  if (frame.empty() || frame.type() != CV_8UC3)
    throw InputError("a frame to draw on must be an 8-bit colour image");
  cv::Mat img = frame.clone();
  cv::Mat silhouette = cv::Mat::zeros(frame.size(), CV_8UC1);
  for (int f = 0; f < F.rows(); ++f) {
    std::vector<cv::Point> tri;
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const int v = F(f, k);
      if (v < 0 || v >= V.rows()) { ok = false; break; }
      const Eigen::Vector2d p = camera.project(V.row(v).transpose());
      if (!p.allFinite() || std::abs(p.x()) > 1e6 || std::abs(p.y()) > 1e6) { ok = false; break; }
      tri.emplace_back(static_cast<int>(std::lround(p.x() * 16)), static_cast<int>(std::lround(p.y() * 16)));
    }
    if (ok) cv::fillConvexPoly(silhouette, tri, 255, cv::LINE_8, 4);
  }
  cv::Mat tint(img.size(), CV_8UC3, cv::Scalar(255, 160, 0));
  cv::Mat blended;
  cv::addWeighted(img, 0.55, tint, 0.45, 0, blended);
  blended.copyTo(img, silhouette);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(silhouette, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  cv::drawContours(img, contours, -1, cv::Scalar(255, 255, 0), 1, cv::LINE_AA);
  for (const auto& b : lifted.skeleton.bones) {
    const Eigen::Vector2d h = camera.project(b.head), t = camera.project(b.tail);
    if (!h.allFinite() || !t.allFinite()) continue;
    const double z = 0.5 * (b.head.z() + b.tail.z());
    const cv::Scalar colour = z > 1e-9 ? cv::Scalar(0, 255, 0) : z < -1e-9 ? cv::Scalar(0, 0, 255) : cv::Scalar(255, 255, 255);
    cv::line(img, cv::Point2d(h.x(), h.y()), cv::Point2d(t.x(), t.y()), colour, 2, cv::LINE_AA);
    cv::circle(img, cv::Point2d(h.x(), h.y()), 3, colour, cv::FILLED, cv::LINE_AA);
  }
  return img;
}

}  // namespace s3o
