#include "s3o/skeleton_update/joint_positions.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "s3o/skeleton_update/skeleton_growth.h"

namespace s3o {

JointUpdate update_joints(const ArticulatedModel& model, const SkeletonUpdateOptions& options) {
  options.Check();
  model.Check();
  const Skeleton& S = model.skeleton;
  const int B = S.size(), N = model.num_vertices();
  const Eigen::MatrixXd& W = model.weights;
  const double t_r = options.joint_weight_threshold;
  JointUpdate out;
  std::vector<Eigen::Vector3d> head(B), tail(B);
  for (int b = 0; b < B; ++b) head[b] = S.bones[b].head;
  for (int c = 1; c < B; ++c) {
    const int p = S.bones[c].parent;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int count = 0;
    for (int n = 0; n < N; ++n)
      if (W(n, p) >= t_r && W(n, c) >= t_r) {
        sum += model.vertices.row(n).transpose();
        ++count;
      }
    if (count > 0) {
      const Eigen::Vector3d mean = sum / count;
      const Eigen::Vector3d edge = S.bones[c].tail - S.bones[c].head;
      if (options.joints_along_edge && edge.norm() > 1e-12) {
        const Eigen::Vector3d d = edge.normalized();
        head[c] += (mean - head[c]).dot(d) * d;
      } else {
        head[c] = mean;
      }
      ++out.moved;
    } else {
      ++out.kept;
    }
  }
  // The continuing child of each bone: its head was nearest the bone's tail.
  std::vector<int> next(B, -1);
  std::vector<double> best(B, INFINITY);
  for (int c = 1; c < B; ++c) {
    const int p = S.bones[c].parent;
    const double d = (S.bones[c].head - S.bones[p].tail).norm();
    if (d < best[p]) {
      best[p] = d;
      next[p] = c;
    }
  }
  const std::vector<std::vector<int>> part = dominated_vertices(W);
  for (int b = 0; b < B; ++b) {
    const Bone& bone = S.bones[b];
    if (next[b] >= 0) {
      tail[b] = head[next[b]];
      continue;
    }
    const Eigen::Vector3d offset = bone.tail - bone.head;
    tail[b] = head[b] + offset;
    if (!(offset.norm() > 1e-12)) continue;
    const Eigen::Vector3d d = offset.normalized();
    double reach = -INFINITY;
    for (int n : part[b]) reach = std::max(reach, (model.vertices.row(n).transpose() - head[b]).dot(d));
    if (reach > 1e-9 * offset.norm()) tail[b] = head[b] + d * reach;
  }
  // A bone whose two ends came together keeps its old length along its old direction.
  for (int b = 0; b < B; ++b)
    if (!((tail[b] - head[b]).norm() > 1e-9 * std::max(1.0, skeleton_extent(S))))
      tail[b] = head[b] + (S.bones[b].tail - S.bones[b].head);

  std::vector<EditedBone> bones = unchanged_bones(model);
  double shift = 0;
  for (int b = 0; b < B; ++b) {
    shift = std::max({shift, (head[b] - S.bones[b].head).norm(), (tail[b] - S.bones[b].tail).norm()});
    bones[b].bone.head = head[b];
    bones[b].bone.tail = tail[b];
  }
  const double extent = skeleton_extent(S);
  out.max_shift = extent > 0 ? shift / extent : 0;
  std::vector<std::string> changes;
  if (out.max_shift > 1e-9) {
    char line[128];
    std::snprintf(line, sizeof line, "joints: %d placed from their vertices, %d kept; largest move %.3g of the skeleton",
                  out.moved, out.kept, out.max_shift);
    changes.push_back(line);
  }
  out.edit = apply_edit(model, bones, model.symmetric_bones, std::move(changes), options);
  return out;
}

ArticulatedModel aim_leaves(const ArticulatedModel& model, const SkeletonUpdateOptions& options) {
  options.Check();
  model.Check();
  ArticulatedModel out = model;
  const Skeleton& S = model.skeleton;
  const double floor = 1e-6 * std::max(1.0, skeleton_extent(S));
  const std::vector<std::vector<int>> part = dominated_vertices(model.weights);
  for (int b : end_bones(S)) {
    if (part[b].size() < 4) continue;
    const Eigen::Vector3d head = S.bones[b].head;
    std::vector<double> dist;
    dist.reserve(part[b].size());
    for (int n : part[b]) dist.push_back((model.vertices.row(n).transpose() - head).norm());
    std::vector<double> sorted = dist;
    const size_t k = static_cast<size_t>(options.leaf_tip_quantile * (sorted.size() - 1));
    std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
    const double cut = sorted[k];
    Eigen::Vector3d tip = Eigen::Vector3d::Zero();
    int count = 0;
    for (size_t i = 0; i < part[b].size(); ++i)
      if (dist[i] >= cut) {
        tip += model.vertices.row(part[b][i]).transpose();
        ++count;
      }
    tip /= count;
    // A tip at the head (a part all around its joint) leaves the bone as it was.
    if ((tip - head).norm() > floor) out.skeleton.bones[b].tail = tip;
  }
  out.Check();
  return out;
}

}  // namespace s3o
