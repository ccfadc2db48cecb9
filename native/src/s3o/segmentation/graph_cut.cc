#include "s3o/segmentation/graph_cut.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc/detail/gcgraph.hpp>

namespace s3o {

namespace {

double diff2(const cv::Vec3b& a, const cv::Vec3b& b) {
  const double d0 = a[0] - b[0], d1 = a[1] - b[1], d2 = a[2] - b[2];
  return d0 * d0 + d1 * d1 + d2 * d2;
}

}  // namespace

cv::Mat graph_cut(const cv::Mat& image, const cv::Mat& log_odds, const cv::Mat& fixed,
                  double smoothness) {
  CV_Assert(image.type() == CV_8UC3 && log_odds.type() == CV_32F && fixed.type() == CV_8UC1);
  CV_Assert(image.size() == log_odds.size() && image.size() == fixed.size());
  const int W = image.cols, H = image.rows;
  cv::Mat out = cv::Mat::zeros(H, W, CV_8UC1);
  if (W == 0 || H == 0) return out;

  // beta = 1 / (2 <|I_p - I_q|^2>) over the 8-neighbour pairs, as GrabCut.
  double total = 0, pairs = 0;
  for (int y = 0; y < H; ++y) {
    const cv::Vec3b* p = image.ptr<cv::Vec3b>(y);
    const cv::Vec3b* up = y > 0 ? image.ptr<cv::Vec3b>(y - 1) : nullptr;
    for (int x = 0; x < W; ++x) {
      if (x > 0) total += diff2(p[x], p[x - 1]), pairs += 1;
      if (up) {
        total += diff2(p[x], up[x]), pairs += 1;
        if (x > 0) total += diff2(p[x], up[x - 1]), pairs += 1;
        if (x + 1 < W) total += diff2(p[x], up[x + 1]), pairs += 1;
      }
    }
  }
  const double beta = total > 0 && pairs > 0 ? 1.0 / (2 * total / pairs) : 0;
  const double straight = smoothness, diagonal = smoothness / std::sqrt(2.0);
  // A fixed pixel costs more to flip than all its edges and any unary can outweigh.
  double largest = 0;
  for (int y = 0; y < H; ++y) {
    const float* L = log_odds.ptr<float>(y);
    for (int x = 0; x < W; ++x) largest = std::max(largest, static_cast<double>(std::abs(L[x])));
  }
  const double hard = 9 * smoothness + largest + 1;

  cv::detail::GCGraph<double> graph(W * H, 2 * 4 * W * H);
  for (int y = 0; y < H; ++y) {
    const cv::Vec3b* p = image.ptr<cv::Vec3b>(y);
    const cv::Vec3b* up = y > 0 ? image.ptr<cv::Vec3b>(y - 1) : nullptr;
    const float* L = log_odds.ptr<float>(y);
    const uchar* f = fixed.ptr<uchar>(y);
    for (int x = 0; x < W; ++x) {
      const int v = graph.addVtx();
      // Source = subject: the source capacity is what labelling the pixel background costs.
      if (f[x] == kCutSubject) graph.addTermWeights(v, hard, 0);
      else if (f[x] == kCutBackground) graph.addTermWeights(v, 0, hard);
      else graph.addTermWeights(v, std::max(0.f, L[x]), std::max(0.f, -L[x]));
      if (smoothness <= 0) continue;
      if (x > 0) {
        const double w = straight * std::exp(-beta * diff2(p[x], p[x - 1]));
        graph.addEdges(v, v - 1, w, w);
      }
      if (up) {
        const double w = straight * std::exp(-beta * diff2(p[x], up[x]));
        graph.addEdges(v, v - W, w, w);
        if (x > 0) {
          const double d = diagonal * std::exp(-beta * diff2(p[x], up[x - 1]));
          graph.addEdges(v, v - W - 1, d, d);
        }
        if (x + 1 < W) {
          const double d = diagonal * std::exp(-beta * diff2(p[x], up[x + 1]));
          graph.addEdges(v, v - W + 1, d, d);
        }
      }
    }
  }
  if (smoothness <= 0) {
    // No edges: each pixel takes its own better label (GCGraph needs at least one edge).
    for (int y = 0; y < H; ++y) {
      const float* L = log_odds.ptr<float>(y);
      const uchar* f = fixed.ptr<uchar>(y);
      uchar* o = out.ptr<uchar>(y);
      for (int x = 0; x < W; ++x)
        o[x] = (f[x] == kCutSubject || (f[x] == kCutFree && L[x] > 0)) ? 255 : 0;
    }
    return out;
  }
  if (W * H == 1) {
    out.at<uchar>(0, 0) = (fixed.at<uchar>(0, 0) == kCutSubject ||
                           (fixed.at<uchar>(0, 0) == kCutFree && log_odds.at<float>(0, 0) > 0)) ? 255 : 0;
    return out;
  }
  graph.maxFlow();
  for (int y = 0; y < H; ++y) {
    uchar* o = out.ptr<uchar>(y);
    for (int x = 0; x < W; ++x) o[x] = graph.inSourceSegment(y * W + x) ? 255 : 0;
  }
  return out;
}

void apply_strokes(cv::Mat& mask, const cv::Mat& strokes) {
  if (strokes.empty()) return;
  mask.setTo(255, strokes == kCutSubject);
  mask.setTo(0, strokes == kCutBackground);
}

}  // namespace s3o
