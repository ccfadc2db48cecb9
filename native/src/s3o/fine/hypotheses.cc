#include "s3o/fine/hypotheses.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "s3o/core/error.h"

namespace s3o {

namespace {

Eigen::Matrix3d rotation_of(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

Eigen::Vector3d angle_axis_of(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

double segment_distance(const Eigen::Vector2d& a0, const Eigen::Vector2d& a1, const Eigen::Vector2d& b0,
                        const Eigen::Vector2d& b1) {
  auto point_segment = [](const Eigen::Vector2d& p, const Eigen::Vector2d& s0, const Eigen::Vector2d& s1) {
    const Eigen::Vector2d d = s1 - s0;
    const double l2 = d.squaredNorm();
    const double u = l2 > 1e-18 ? std::clamp((p - s0).dot(d) / l2, 0.0, 1.0) : 0.0;
    return (s0 + u * d - p).norm();
  };
  auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) { return u.x() * v.y() - u.y() * v.x(); };
  const Eigen::Vector2d r = a1 - a0, s = b1 - b0;
  const double den = cross(r, s);
  if (std::abs(den) > 1e-12) {
    const double u = cross(b0 - a0, s) / den, v = cross(b0 - a0, r) / den;
    if (u >= 0 && u <= 1 && v >= 0 && v <= 1) return 0.0;  // they cross
  }
  return std::min({point_segment(a0, b0, b1), point_segment(a1, b0, b1), point_segment(b0, a0, a1),
                   point_segment(b1, a0, a1)});
}

}  // namespace

void HypothesisOptions::Check() const {
  require(retry_iou >= 0 && retry_iou <= 1, "hypotheses.retry_iou must be between 0 and 1");
  require(overlap >= 0 && std::isfinite(overlap), "hypotheses.overlap must be non-negative");
  require(margin >= 0 && std::isfinite(margin), "hypotheses.margin must be non-negative");
}

std::vector<std::vector<int>> limb_groups(const Skeleton& skeleton,
                                          const std::vector<std::array<int, 2>>& symmetric_bones) {
  const int P = static_cast<int>(symmetric_bones.size());
  const int B = skeleton.size();
  std::vector<int> root(P);
  std::iota(root.begin(), root.end(), 0);
  std::function<int(int)> find = [&](int k) { return root[k] == k ? k : root[k] = find(root[k]); };
  std::vector<int> pair_of(B, -1);
  for (int k = 0; k < P; ++k)
    for (int b : symmetric_bones[k])
      if (b >= 0 && b < B) pair_of[b] = k;
  for (int k = 0; k < P; ++k) {
    const int a = symmetric_bones[k][0], b = symmetric_bones[k][1];
    if (a < 0 || a >= B || b < 0 || b >= B) continue;
    const int pa = skeleton.bones[a].parent, pb = skeleton.bones[b].parent;
    if (pa >= 0 && pb >= 0 && pair_of[pa] >= 0 && pair_of[pa] == pair_of[pb]) {
      const int x = find(k), y = find(pair_of[pa]);
      if (x != y) root[std::max(x, y)] = std::min(x, y);
    }
  }
  std::vector<std::vector<int>> groups;
  std::vector<int> index(P, -1);
  for (int k = 0; k < P; ++k) {
    const int r = find(k);
    if (index[r] < 0) {
      index[r] = static_cast<int>(groups.size());
      groups.emplace_back();
    }
    groups[index[r]].push_back(k);
  }
  return groups;
}

Eigen::Vector3d mirrored_rotation(const Eigen::Vector3d& w) { return Eigen::Vector3d(-w.x(), -w.y(), w.z()); }

namespace {

// R'_c = A_parent(c)^-1 R_partner(c) A_c for the bones c with use[c].
void carry_over(const FitState& state, const FramePose& pose, const std::vector<uint8_t>& use, FramePose* out) {
  const int B = pose.num_bones();
  if (static_cast<int>(state.symmetry_maps.size()) != B || static_cast<int>(state.partner.size()) != B)
    throw Error("the fit state has no symmetry maps");
  for (int c = 1; c < B; ++c) {
    if (!use[c]) continue;
    const int d = state.partner[c];
    const int parent = state.skeleton.bones[c].parent;
    const Eigen::Matrix3d& Ap = state.symmetry_maps[parent].A;
    const Eigen::Matrix3d& Ac = state.symmetry_maps[c].A;
    const Eigen::Matrix3d R = Ap.inverse() * rotation_of(pose.rotations.row(d).transpose()) * Ac;
    // Ap, Ac are a rotation times a reflection: R is a rotation up to rounding.
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d U = svd.matrixU();
    if ((U * svd.matrixV().transpose()).determinant() < 0) U.col(2) *= -1;
    out->rotations.row(c) = angle_axis_of(U * svd.matrixV().transpose()).transpose();
  }
}

}  // namespace

FramePose swap_limbs(const FitState& state, const FramePose& pose, const std::vector<int>& pairs) {
  FramePose out = pose;
  const int B = pose.num_bones();
  std::vector<uint8_t> use(B, 0);
  for (int k : pairs) {
    if (k < 0 || k >= static_cast<int>(state.symmetric_bones.size())) continue;
    for (int b : state.symmetric_bones[k])
      if (b > 0 && b < B) use[b] = 1;
  }
  carry_over(state, pose, use, &out);
  return out;
}

FramePose mirror_in_depth(const FitState& state, const FramePose& pose) {
  FramePose out = pose;
  const int B = pose.num_bones();
  const Eigen::Matrix3d D = Eigen::Vector3d(1, 1, -1).asDiagonal();  // camera depth reflection
  const Eigen::Matrix3d M = Eigen::Vector3d(1, 1, -1).asDiagonal();  // canonical z reflection
  out.rotations.row(0) = angle_axis_of(D * rotation_of(pose.rotations.row(0).transpose()) * M).transpose();
  carry_over(state, pose, std::vector<uint8_t>(B, 1), &out);
  return out;
}

FramePose turn_around(const FramePose& pose) {
  FramePose out = pose;
  const Eigen::Matrix3d Ry = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  out.rotations.row(0) = angle_axis_of(Ry * rotation_of(pose.rotations.row(0).transpose())).transpose();
  return out;
}

std::vector<Hypothesis> pose_hypotheses(const FitState& state, const FramePose& pose,
                                        const HypothesisOptions& options) {
  options.Check();
  std::vector<Hypothesis> out;
  out.push_back({"as is", pose});
  if (options.limbs) {
    const auto groups = limb_groups(state.skeleton, state.symmetric_bones);
    for (size_t g = 0; g < groups.size(); ++g)
      out.push_back({"limb group " + std::to_string(g) + " swapped", swap_limbs(state, pose, groups[g])});
    if (groups.size() > 1) {
      std::vector<int> all;
      for (const auto& g : groups) all.insert(all.end(), g.begin(), g.end());
      out.push_back({"all limbs swapped", swap_limbs(state, pose, all)});
    }
  }
  if (options.mirror) out.push_back({"mirrored in depth", mirror_in_depth(state, pose)});
  if (options.turn) out.push_back({"turned around", turn_around(pose)});
  return out;
}

Agreement frame_agreement(const FitState& state, const Observations& obs, int t, int from, double truncate,
                          const std::shared_ptr<const RayDevice>& device) {
  Agreement a;
  const FrameRender r = render_frame(state, t, false, device);
  const FrameObservation& o = obs.frames.at(t);
  a.iou = o.usable ? silhouette_iou(r.silhouette, o.mask) : 1.0;
  const bool forward = from == t - 1 && obs.has_flow(from);
  const bool backward = from == t + 1 && obs.has_flow(t);
  if (forward || backward) {
    const FrameRender f = render_frame(state, from, true, device);
    const PairObservation& p = obs.pairs[forward ? from : t];
    const cv::Mat& flow = forward ? *p.forward : *p.backward;
    const cv::Mat& valid = forward ? p.forward_valid : p.backward_valid;
    const cv::Mat& mask = obs.frames[from].mask;
    double sum = 0;
    for (int n = 0; n < static_cast<int>(f.visible.size()); ++n) {
      if (!f.visible[n] || !f.in_front[n] || !r.in_front[n]) continue;
      const double u = f.uv(n, 0), v = f.uv(n, 1);
      const int iu = static_cast<int>(std::floor(u)), iv = static_cast<int>(std::floor(v));
      if (iu < 0 || iv < 0 || iu >= flow.cols || iv >= flow.rows) continue;
      if (valid.at<uint8_t>(iv, iu) == 0) continue;
      if (!mask.empty() && mask.at<uint8_t>(iv, iu) == 0) continue;
      double fl[2];
      sample_bilinear<2>(flow, u, v, fl);
      const double du = r.uv(n, 0) - (u + fl[0]), dv = r.uv(n, 1) - (v + fl[1]);
      sum += std::min(truncate, std::sqrt(du * du + dv * dv));
      ++a.flow_points;
    }
    a.flow_error = a.flow_points > 0 ? sum / a.flow_points : 0.0;
  }
  a.score = 100.0 * (1.0 - a.iou) + a.flow_error;
  return a;
}

bool limbs_overlap(const FitState& state, int t, double overlap) {
  if (state.symmetric_bones.empty()) return false;
  const PinholeCamera camera = state.current_camera();
  const std::vector<Eigen::Matrix4d> G = bone_transforms(state.skeleton, state.poses.at(t));
  const int B = state.skeleton.size();
  auto project_bone = [&](int b, const Eigen::Vector3d& x, Eigen::Vector2d* uv, double* z) {
    const Eigen::Vector3d X = G[b].topLeftCorner<3, 3>() * x + G[b].topRightCorner<3, 1>();
    *z = X.z();
    return project(camera, X, uv);
  };
  for (const auto& pr : state.symmetric_bones) {
    const int a = pr[0], b = pr[1];
    if (a < 0 || a >= B || b < 0 || b >= B) continue;
    Eigen::Vector2d a0, a1, b0, b1;
    double za0, za1, zb0, zb1;
    const Bone &A = state.skeleton.bones[a], &Bb = state.skeleton.bones[b];
    if (!project_bone(a, A.head, &a0, &za0) || !project_bone(a, A.tail, &a1, &za1) ||
        !project_bone(b, Bb.head, &b0, &zb0) || !project_bone(b, Bb.tail, &b1, &zb1))
      continue;
    const double za = 0.5 * (za0 + za1), zb = 0.5 * (zb0 + zb1);
    const double ra = za > 1e-9 ? A.radius * camera.fx / za : 0, rb = zb > 1e-9 ? Bb.radius * camera.fx / zb : 0;
    if (segment_distance(a0, a1, b0, b1) < overlap * (ra + rb)) return true;
  }
  return false;
}

}  // namespace s3o
