#include "s3o/skeleton_update/skeleton_edit.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <queue>
#include <set>

#include <Eigen/Eigenvalues>

#include "s3o/articulation/skinning.h"
#include "s3o/core/error.h"
#include "s3o/skeleton_update/motion_transfer.h"

namespace s3o {

namespace {

// A parents-first order of the bones (list indices), keeping the list's order wherever it
// already is one (Kahn's algorithm taking the lowest ready index first).
std::vector<int> parents_first(const std::vector<EditedBone>& bones) {
  const int B = static_cast<int>(bones.size());
  std::vector<std::vector<int>> children(B);
  int roots = 0;
  for (int i = 0; i < B; ++i) {
    const int p = bones[i].bone.parent;
    if (p < 0) {
      ++roots;
    } else if (p >= B || p == i) {
      throw Error("an edited bone has a parent out of range");
    } else {
      children[p].push_back(i);
    }
  }
  if (roots != 1) throw Error("an edit of the skeleton must leave exactly one root");
  std::priority_queue<int, std::vector<int>, std::greater<int>> ready;
  for (int i = 0; i < B; ++i)
    if (bones[i].bone.parent < 0) ready.push(i);
  std::vector<int> order;
  while (!ready.empty()) {
    const int i = ready.top();
    ready.pop();
    order.push_back(i);
    for (int c : children[i]) ready.push(c);
  }
  if (static_cast<int>(order.size()) != B) throw Error("an edit of the skeleton made a cycle");
  return order;
}

double point_segment_distance(const Eigen::Vector3d& x, const Eigen::Vector3d& a,
                              const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double l2 = d.squaredNorm();
  const double s = l2 > 0 ? std::clamp((x - a).dot(d) / l2, 0.0, 1.0) : 0.0;
  return (x - (a + s * d)).norm();
}

// Shares old column `w` (the weight of one old bone, per vertex) among the bones `sharers`
// (new indices) by their Gaussians' densities, writing into W; `fixed_nnz[n]` counts the
// other nonzeros of row n so far, for the cap. Done per vertex by share_columns().
struct ShareGroup {
  int old_bone = -1;
  std::vector<int> sharers;  // new bone indices
};

void share_columns(const Eigen::MatrixXd& V, const Eigen::MatrixXd& W_old,
                   const std::vector<ShareGroup>& groups, const GaussianBones& G, int cap,
                   Eigen::MatrixXd* W) {
  const int N = static_cast<int>(V.rows());
  std::vector<Eigen::Matrix3d> Q(G.size());
  for (int b = 0; b < G.size(); ++b) Q[b] = G.precision(b);
  for (int n = 0; n < N; ++n) {
    int fixed = 0;
    for (int b = 0; b < W->cols(); ++b) fixed += (*W)(n, b) > 0;
    struct Candidate {
      double value;  // the share if it were alone: old weight * density fraction
      int group, member;
    };
    std::vector<std::vector<double>> dens(groups.size());
    std::vector<std::vector<int>> order(groups.size());
    std::vector<int> kept(groups.size(), 0);
    int slots = cap - fixed;
    std::vector<Candidate> extra;
    for (size_t g = 0; g < groups.size(); ++g) {
      const double w = W_old(n, groups[g].old_bone);
      if (!(w > 0)) continue;
      const Eigen::Vector3d x = V.row(n).transpose();
      const auto& s = groups[g].sharers;
      std::vector<double> logd(s.size());
      double top = -INFINITY;
      for (size_t k = 0; k < s.size(); ++k) {
        const Eigen::Vector3d d = x - G.centers.row(s[k]).transpose();
        logd[k] = -0.5 * d.dot(Q[s[k]] * d);
        top = std::max(top, logd[k]);
      }
      double sum = 0;
      dens[g].resize(s.size());
      for (size_t k = 0; k < s.size(); ++k) sum += dens[g][k] = std::exp(logd[k] - top);
      for (double& d : dens[g]) d /= sum;  // sum >= 1 (the top term is exp(0))
      order[g].resize(s.size());
      for (size_t k = 0; k < s.size(); ++k) order[g][k] = static_cast<int>(k);
      std::stable_sort(order[g].begin(), order[g].end(),
                       [&](int a, int b) { return dens[g][a] > dens[g][b]; });
      kept[g] = 1;  // every old bone keeps at least its best section: its total is kept
      --slots;
      for (size_t k = 1; k < s.size(); ++k)
        extra.push_back({w * dens[g][order[g][k]], static_cast<int>(g), static_cast<int>(k)});
    }
    // The remaining slots to the largest shares (each group's sections in density order).
    std::stable_sort(extra.begin(), extra.end(),
                     [](const Candidate& a, const Candidate& b) { return a.value > b.value; });
    for (const Candidate& c : extra) {
      if (slots <= 0) break;
      if (c.member != kept[c.group]) continue;  // keep each group's sections contiguous in order
      ++kept[c.group];
      --slots;
    }
    for (size_t g = 0; g < groups.size(); ++g) {
      if (kept[g] == 0) continue;
      const double w = W_old(n, groups[g].old_bone);
      double sum = 0;
      for (int k = 0; k < kept[g]; ++k) sum += dens[g][order[g][k]];
      for (int k = 0; k < kept[g]; ++k) {
        const int m = order[g][k];
        (*W)(n, groups[g].sharers[m]) += w * dens[g][m] / sum;  // sum >= the best density > 0
      }
    }
  }
}

}  // namespace

double skeleton_extent(const Skeleton& skeleton) {
  if (skeleton.bones.empty()) return 0;
  Eigen::Vector3d lo = skeleton.bones[0].head, hi = lo;
  for (const Bone& b : skeleton.bones) {
    lo = lo.cwiseMin(b.head).cwiseMin(b.tail);
    hi = hi.cwiseMax(b.head).cwiseMax(b.tail);
  }
  return (hi - lo).norm();
}

std::vector<int> mirror_bones(const ArticulatedModel& model) {
  const int B = model.skeleton.size();
  std::vector<int> out(B, -1);
  for (const auto& pr : model.symmetric_bones)
    if (pr[0] >= 0 && pr[0] < B && pr[1] >= 0 && pr[1] < B && pr[0] != pr[1]) {
      out[pr[0]] = pr[1];
      out[pr[1]] = pr[0];
    }
  return out;
}

std::vector<std::vector<int>> dominated_vertices(const Eigen::MatrixXd& W) {
  std::vector<std::vector<int>> out(W.cols());
  const std::vector<int> dom = dominant_bones(W);
  for (int n = 0; n < static_cast<int>(dom.size()); ++n) out[dom[n]].push_back(n);
  return out;
}

std::string unique_name(const std::string& base, const std::vector<std::string>& taken) {
  const std::set<std::string> used(taken.begin(), taken.end());
  if (!used.count(base)) return base;
  for (int k = 2;; ++k) {
    const std::string name = base + "." + std::to_string(k);
    if (!used.count(name)) return name;
  }
}

std::vector<EditedBone> unchanged_bones(const ArticulatedModel& model) {
  std::vector<EditedBone> out(model.skeleton.size());
  for (int b = 0; b < model.skeleton.size(); ++b) {
    EditedBone& e = out[b];
    e.bone = model.skeleton.bones[b];
    e.source = b;
    e.origin = b;
    e.keep_gaussian = b;
    e.weight_of = {b};
  }
  return out;
}

SkeletonEdit apply_edit(const ArticulatedModel& old, const std::vector<EditedBone>& bones,
                        const std::vector<std::array<int, 2>>& symmetric,
                        std::vector<std::string> changes, const SkeletonUpdateOptions& options) {
  const int B_old = old.skeleton.size(), N = old.num_vertices();
  const int B = static_cast<int>(bones.size());
  if (B == 0) throw Error("an edit of the skeleton must leave at least one bone");
  const std::vector<int> order = parents_first(bones);
  std::vector<int> pos(B);
  for (int k = 0; k < B; ++k) pos[order[k]] = k;

  SkeletonEdit edit;
  ArticulatedModel& m = edit.model;
  m.vertices = old.vertices;
  m.faces = old.faces;
  m.camera = old.camera;
  m.canonical_frame = old.canonical_frame;
  std::vector<int> source(B);
  edit.origin.resize(B);
  for (int k = 0; k < B; ++k) {
    const EditedBone& e = bones[order[k]];
    if (e.source < 0 || e.source >= B_old) throw Error("an edited bone has no source bone");
    Bone bone = e.bone;
    bone.parent = bone.parent < 0 ? -1 : pos[bone.parent];
    m.skeleton.bones.push_back(bone);
    source[k] = e.source;
    edit.origin[k] = e.origin;
  }
  m.skeleton.Check();

  // Gaussians.
  bool derive = false;
  for (const EditedBone& e : bones) derive |= e.gaussian == EditedBone::GaussianFrom::kDerive;
  GaussianBones derived;
  if (derive) derived = gaussian_bones_from_skeleton(m.skeleton, options.skinning);
  m.gaussians.centers.resize(B, 3);
  m.gaussians.scales.resize(B, 3);
  m.gaussians.orientations.resize(B);
  for (int k = 0; k < B; ++k) {
    const EditedBone& e = bones[order[k]];
    switch (e.gaussian) {
      case EditedBone::GaussianFrom::kKeep:
        if (e.keep_gaussian < 0 || e.keep_gaussian >= B_old)
          throw Error("an edited bone keeps the Gaussian of a bone out of range");
        m.gaussians.centers.row(k) = old.gaussians.centers.row(e.keep_gaussian);
        m.gaussians.scales.row(k) = old.gaussians.scales.row(e.keep_gaussian);
        m.gaussians.orientations[k] = old.gaussians.orientations[e.keep_gaussian];
        break;
      case EditedBone::GaussianFrom::kDerive:
        m.gaussians.centers.row(k) = derived.centers.row(k);
        m.gaussians.scales.row(k) = derived.scales.row(k);
        m.gaussians.orientations[k] = derived.orientations[k];
        if (e.has_center) m.gaussians.centers.row(k) = e.center.transpose();
        break;
      case EditedBone::GaussianFrom::kGiven:
        m.gaussians.centers.row(k) = e.given_center.transpose();
        m.gaussians.scales.row(k) = e.given_scales.transpose();
        m.gaussians.orientations[k] = e.given_orientation;
        break;
    }
  }
  m.gaussians.Check();

  // Skin weights: summed columns first, then the shared ones (which fill the slots left).
  m.weights = Eigen::MatrixXd::Zero(N, B);
  std::map<int, ShareGroup> shares;
  for (int k = 0; k < B; ++k) {
    const EditedBone& e = bones[order[k]];
    if (e.share_of >= 0) {
      if (e.share_of >= B_old) throw Error("an edited bone shares the weights of a bone out of range");
      shares[e.share_of].old_bone = e.share_of;
      shares[e.share_of].sharers.push_back(k);
      continue;
    }
    for (int b : e.weight_of) {
      if (b < 0 || b >= B_old) throw Error("an edited bone takes the weights of a bone out of range");
      m.weights.col(k) += old.weights.col(b);
    }
  }
  if (!shares.empty()) {
    std::vector<ShareGroup> groups;
    for (auto& [b, g] : shares) groups.push_back(g);
    share_columns(old.vertices, old.weights, groups, m.gaussians, options.skinning.max_influences,
                  &m.weights);
  }

  m.poses = transfer_motion(old.skeleton, old.poses, m.skeleton, source);

  std::set<int> paired;
  for (const auto& pr : symmetric) {
    if (pr[0] < 0 || pr[0] >= B || pr[1] < 0 || pr[1] >= B) continue;
    const int a = pos[pr[0]], b = pos[pr[1]];
    if (a == b || paired.count(a) || paired.count(b)) continue;
    paired.insert(a);
    paired.insert(b);
    m.symmetric_bones.push_back({std::min(a, b), std::max(a, b)});
  }
  edit.changes = std::move(changes);
  m.Check();
  return edit;
}

SkeletonEdit split_bones(const ArticulatedModel& model, const std::vector<BoneSplit>& splits,
                         const SkeletonUpdateOptions& options) {
  const int B = model.skeleton.size();
  std::map<int, const BoneSplit*> plan;
  for (const BoneSplit& s : splits) {
    if (s.bone < 0 || s.bone >= B) throw InputError("a bone to split is out of range");
    if (plan.count(s.bone)) throw InputError("a bone can be split only once at a time");
    if (s.joints.size() < 2) throw InputError("a bone split needs at least two joints");
    if (!s.centers.empty() && s.centers.size() + 1 != s.joints.size())
      throw InputError("a bone split needs one Gaussian centre per section");
    for (const auto& j : s.joints)
      if (!j.allFinite()) throw InputError("a bone split has a non-finite joint");
    plan[s.bone] = &s;
  }
  const std::vector<EditedBone> same = unchanged_bones(model);
  std::vector<std::string> names;
  for (const Bone& b : model.skeleton.bones) names.push_back(b.name);
  std::vector<EditedBone> out;
  std::vector<std::vector<int>> sections(B);  // list indices of each old bone's sections
  std::vector<std::string> changes;
  for (int b = 0; b < B; ++b) {
    const Bone& old = model.skeleton.bones[b];
    // The list index of the bone this one hangs from.
    int parent = -1;
    if (old.parent >= 0) {
      const std::vector<int>& s = sections[old.parent];
      parent = s[0];
      double best = INFINITY;
      for (int i : s) {
        const double d = point_segment_distance(old.head, out[i].bone.head, out[i].bone.tail);
        if (d < best - 1e-12) {
          best = d;
          parent = i;
        }
      }
    }
    auto it = plan.find(b);
    if (it == plan.end() || it->second->joints.size() == 2) {
      EditedBone e = same[b];
      e.bone.parent = parent;
      if (it != plan.end()) {  // one section: the bone's geometry changes, nothing else
        e.bone.head = it->second->joints[0];
        e.bone.tail = it->second->joints[1];
      }
      sections[b].push_back(static_cast<int>(out.size()));
      out.push_back(e);
      continue;
    }
    const BoneSplit& s = *it->second;
    const int k = static_cast<int>(s.joints.size()) - 1;
    std::string line = "split " + old.name + " into";
    for (int i = 0; i < k; ++i) {
      EditedBone e;
      e.bone = old;
      if (i > 0) {
        e.bone.name = unique_name(old.name + "." + std::to_string(i), names);
        names.push_back(e.bone.name);
      }
      e.bone.parent = i == 0 ? parent : sections[b].back();
      e.bone.head = s.joints[i];
      e.bone.tail = s.joints[i + 1];
      e.source = b;
      e.origin = -1;
      e.gaussian = EditedBone::GaussianFrom::kDerive;
      if (!s.centers.empty()) {
        e.has_center = true;
        e.center = s.centers[i];
      }
      e.share_of = b;
      line += " " + e.bone.name;
      sections[b].push_back(static_cast<int>(out.size()));
      out.push_back(e);
    }
    changes.push_back(line);
  }
  std::vector<std::array<int, 2>> symmetric;
  for (const auto& pr : model.symmetric_bones) {
    const auto& a = sections[pr[0]];
    const auto& c = sections[pr[1]];
    if (a.size() == c.size()) {
      for (size_t i = 0; i < a.size(); ++i) symmetric.push_back({a[i], c[i]});
    } else {
      symmetric.push_back({a[0], c[0]});
    }
  }
  return apply_edit(model, out, symmetric, std::move(changes), options);
}

SkeletonEdit merge_groups(const ArticulatedModel& model, const std::vector<int>& group,
                          const SkeletonUpdateOptions& options) {
  const Skeleton& S = model.skeleton;
  const int B = S.size();
  if (static_cast<int>(group.size()) != B) throw InputError("merging needs a group for every bone");
  std::vector<std::vector<int>> members(B);
  for (int b = 0; b < B; ++b) {
    const int g = group[b];
    if (g < 0 || g >= B || group[g] != g)
      throw InputError("a merge group must be named by its topmost bone");
    if (b != g && (S.bones[b].parent < 0 || group[S.bones[b].parent] != g))
      throw InputError("the bones of a merge group must be connected parent to child");
    members[g].push_back(b);
  }
  const Eigen::VectorXd total = model.weights.colwise().sum().transpose();
  std::vector<EditedBone> out;
  std::vector<int> index(B, -1);  // list index of each old bone's group
  std::vector<std::string> changes;
  const std::vector<EditedBone> same = unchanged_bones(model);
  for (int b = 0; b < B; ++b) {
    const int g = group[b];
    if (g != b) {
      index[b] = index[g];
      continue;
    }
    EditedBone e = same[b];
    e.bone.parent = S.bones[b].parent < 0 ? -1 : index[S.bones[b].parent];
    const std::vector<int>& mem = members[b];
    if (mem.size() > 1) {
      // Motion and name of the heaviest member (ties: the topmost).
      int heavy = mem[0];
      double sum = 0;
      for (int i : mem) {
        if (total[i] > total[heavy]) heavy = i;
        sum += std::max(0.0, total[i]);
      }
      e.bone.name = S.bones[heavy].name;
      e.source = heavy;
      e.origin = -1;
      e.weight_of = mem;
      // The tail at the end of the chain: from the topmost member, on to the member child
      // whose head is nearest the current tail. Only a child that goes on from the tail
      // end (its head nearer the tail than the head) continues the chain: a body merged
      // with a tail that hangs from its hip end keeps its hip-to-shoulder extent, where
      // following the tail would fold the bone back over the hips and leave the front legs
      // and neck hanging off it (creature-s2: root from the hips to the tail's tip).
      int at = b;
      for (;;) {
        int next = -1;
        double best = INFINITY;
        for (int i : mem)
          if (S.bones[i].parent == at) {
            const double d = (S.bones[i].head - S.bones[at].tail).norm();
            if (d < best && d < (S.bones[i].head - S.bones[at].head).norm()) {
              best = d;
              next = i;
            }
          }
        if (next < 0) break;
        at = next;
      }
      e.bone.tail = S.bones[at].tail;
      // Mixture moment matching, weighted by total skin weight (the paper weighs the two
      // Gaussians by a softmax of their weight sums, which for sums of hundreds of vertices
      // is the heavier one alone and leaves the lighter part to its neighbours).
      std::vector<double> w(mem.size());
      for (size_t k = 0; k < mem.size(); ++k)
        w[k] = sum > 0 ? std::max(0.0, total[mem[k]]) / sum : 1.0 / mem.size();
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      double radius = 0;
      for (size_t k = 0; k < mem.size(); ++k) {
        mean += w[k] * model.gaussians.centers.row(mem[k]).transpose();
        radius += w[k] * S.bones[mem[k]].radius;
      }
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (size_t k = 0; k < mem.size(); ++k) {
        const int i = mem[k];
        const Eigen::Matrix3d& O = model.gaussians.orientations[i];
        const Eigen::Vector3d var = model.gaussians.scales.row(i).cwiseInverse().transpose();
        const Eigen::Vector3d d = model.gaussians.centers.row(i).transpose() - mean;
        cov += w[k] * (O.transpose() * var.asDiagonal() * O + d * d.transpose());
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
      const double floor = 1e-12 * std::max(1.0, cov.trace());
      Eigen::Matrix3d O;
      Eigen::Vector3d scales;
      for (int r = 0; r < 3; ++r) {  // largest variance first, like a bone's own axis
        O.row(r) = eig.eigenvectors().col(2 - r).transpose();
        scales[r] = 1.0 / std::max(eig.eigenvalues()[2 - r], floor);
      }
      if (O.determinant() < 0) O.row(2) *= -1;
      e.gaussian = EditedBone::GaussianFrom::kGiven;
      e.given_center = mean;
      e.given_orientation = O;
      e.given_scales = scales;
      e.bone.radius = radius;
      std::string line = "merged";
      for (int i : mem) line += " " + S.bones[i].name;
      changes.push_back(line + " into " + e.bone.name);
    }
    index[b] = static_cast<int>(out.size());
    out.push_back(e);
  }
  std::vector<std::array<int, 2>> symmetric;
  for (const auto& pr : model.symmetric_bones) symmetric.push_back({index[pr[0]], index[pr[1]]});
  return apply_edit(model, out, symmetric, std::move(changes), options);
}

}  // namespace s3o
