#include "s3o/segmentation/motion_cue.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace s3o {

namespace {

// Flow correspondences (p, p + flow(p)) on a grid where `region` is set.
void correspondences(const cv::Mat& flow, const cv::Mat& region, int grid,
                     std::vector<cv::Point2f>* from, std::vector<cv::Point2f>* to) {
  for (int y = grid / 2; y < flow.rows; y += grid) {
    const cv::Vec2f* f = flow.ptr<cv::Vec2f>(y);
    const uchar* r = region.ptr<uchar>(y);
    for (int x = grid / 2; x < flow.cols; x += grid) {
      if (!r[x]) continue;
      from->emplace_back(x + 0.5f, y + 0.5f);
      to->emplace_back(x + 0.5f + f[x][0], y + 0.5f + f[x][1]);
    }
  }
}

}  // namespace

cv::Mat motion_log_odds(const cv::Mat& pull, const cv::Mat& warped, const MotionCueOptions& o) {
  CV_Assert(pull.type() == CV_32FC2 && warped.type() == CV_8UC1 && pull.size() == warped.size());
  cv::Mat out = cv::Mat::zeros(pull.size(), CV_32F);
  const int grid = std::max(1, o.grid);
  cv::Mat inner, outer;
  cv::erode(warped, inner, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  cv::dilate(warped, outer, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(11, 11)));
  outer = ~outer;
  std::vector<cv::Point2f> fa, fb, ba, bb;
  correspondences(pull, inner, grid, &fa, &fb);
  correspondences(pull, outer, grid, &ba, &bb);
  if (fa.size() < 12 || ba.size() < 12) return out;
  // RANSAC in OpenCV draws from a fixed-seed generator, so these fits are repeatable.
  cv::Mat background = cv::findHomography(ba, bb, cv::RANSAC, 1.5);
  cv::Mat subject = cv::estimateAffine2D(fa, fb, cv::noArray(), cv::RANSAC, 1.5);
  if (subject.empty() || background.empty()) return out;
  if (o.stray_fraction > 0) {
    // Under a moving camera the subject is what moves against the background: where the
    // mask's flow follows the background's homography (beyond 3 pixels of it counts as
    // straying), the mask has drifted onto background. Fit the subject's motion to the
    // strays when there are enough of them and the camera moves at all.
    std::vector<cv::Point2f> with_background, sa, sb;
    cv::perspectiveTransform(fa, with_background, background);
    std::vector<double> moves;
    for (size_t i = 0; i < fa.size(); ++i) {
      moves.push_back(cv::norm(with_background[i] - fa[i]));
      if (cv::norm(fb[i] - with_background[i]) > 3.0) sa.push_back(fa[i]), sb.push_back(fb[i]);
    }
    std::nth_element(moves.begin(), moves.begin() + moves.size() / 2, moves.end());
    // A still camera is left alone: a subject (or a dancer's torso) standing still before
    // it is common, and would otherwise be called background.
    if (moves[moves.size() / 2] > o.camera_motion && sa.size() >= 12 &&
        static_cast<double>(sa.size()) >= o.stray_fraction * static_cast<double>(fa.size())) {
      const cv::Mat strays = cv::estimateAffine2D(sa, sb, cv::noArray(), cv::RANSAC, 1.5);
      if (!strays.empty()) subject = strays;
    }
  }
  const cv::Matx23d A(subject);
  const cv::Matx33d H(background);
  const double lim = o.limit;
  cv::parallel_for_(cv::Range(0, pull.rows), [&](const cv::Range& r) {
    for (int y = r.start; y < r.end; ++y) {
      const cv::Vec2f* f = pull.ptr<cv::Vec2f>(y);
      float* l = out.ptr<float>(y);
      for (int x = 0; x < pull.cols; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double tx = px + f[x][0], ty = py + f[x][1];
        const double sx = A(0, 0) * px + A(0, 1) * py + A(0, 2);
        const double sy = A(1, 0) * px + A(1, 1) * py + A(1, 2);
        const double w = H(2, 0) * px + H(2, 1) * py + H(2, 2);
        const double iw = std::abs(w) > 1e-9 ? 1.0 / w : 0.0;
        const double bx = (H(0, 0) * px + H(0, 1) * py + H(0, 2)) * iw;
        const double by = (H(1, 0) * px + H(1, 1) * py + H(1, 2)) * iw;
        double ds = (tx - sx) * (tx - sx) + (ty - sy) * (ty - sy);
        const double db = (tx - bx) * (tx - bx) + (ty - by) * (ty - by);
        const double gap = std::hypot(sx - bx, sy - by);
        const double sigma = o.noise + o.relative * gap;
        if (o.outlier > 0) ds = std::min(ds, o.outlier * o.outlier * sigma * sigma);
        const double v = (db - ds) / (2 * sigma * sigma);
        l[x] = static_cast<float>(std::max(-lim, std::min(lim, v)));
      }
    }
  });
  return out;
}

cv::Mat background_motion_residual(const cv::Mat& pull, const cv::Mat& background, int grid) {
  CV_Assert(pull.type() == CV_32FC2 && background.type() == CV_8UC1 && pull.size() == background.size());
  std::vector<cv::Point2f> a, b;
  correspondences(pull, background, std::max(1, grid), &a, &b);
  if (a.size() < 12) return cv::Mat();
  const cv::Mat h = cv::findHomography(a, b, cv::RANSAC, 1.5);
  if (h.empty()) return cv::Mat();
  const cv::Matx33d H(h);
  cv::Mat out(pull.size(), CV_32F);
  cv::parallel_for_(cv::Range(0, pull.rows), [&](const cv::Range& r) {
    for (int y = r.start; y < r.end; ++y) {
      const cv::Vec2f* f = pull.ptr<cv::Vec2f>(y);
      float* o = out.ptr<float>(y);
      for (int x = 0; x < pull.cols; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double w = H(2, 0) * px + H(2, 1) * py + H(2, 2);
        const double iw = std::abs(w) > 1e-9 ? 1.0 / w : 0.0;
        const double bx = (H(0, 0) * px + H(0, 1) * py + H(0, 2)) * iw;
        const double by = (H(1, 0) * px + H(1, 1) * py + H(1, 2)) * iw;
        o[x] = static_cast<float>(std::hypot(px + f[x][0] - bx, py + f[x][1] - by));
      }
    }
  });
  return out;
}

}  // namespace s3o
