#include "s3o/skeleton_update/skeleton_growth.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "s3o/core/error.h"

namespace s3o {

namespace {

bool edge_direction(const Bone& bone, Eigen::Vector3d* d) {
  const Eigen::Vector3d v = bone.tail - bone.head;
  if (!(v.norm() > 1e-12)) return false;
  *d = v.normalized();
  return true;
}

double part_extent(const ArticulatedModel& model, int b, const std::vector<int>& part) {
  Eigen::Vector3d d;
  if (part.size() < 2 || !edge_direction(model.skeleton.bones[b], &d)) return 0;
  double lo = INFINITY, hi = -INFINITY;
  for (int n : part) {
    const double s = (model.vertices.row(n).transpose() - model.skeleton.bones[b].head).dot(d);
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  return hi - lo;
}

// The k sections of bone b's end part (skeleton_growth.h); false when it has no extent
// beyond its head.
bool sections_of(const ArticulatedModel& model, int b, const std::vector<int>& part, int k,
                 BoneSplit* split) {
  const Bone& bone = model.skeleton.bones[b];
  Eigen::Vector3d d;
  if (part.empty() || !edge_direction(bone, &d)) return false;
  std::vector<double> s(part.size());
  double far = 0;
  for (size_t i = 0; i < part.size(); ++i) {
    s[i] = (model.vertices.row(part[i]).transpose() - bone.head).dot(d);
    far = std::max(far, s[i]);
  }
  if (!(far > 0)) return false;
  std::vector<Eigen::Vector3d> sum(k, Eigen::Vector3d::Zero());
  std::vector<int> count(k, 0);
  for (size_t i = 0; i < part.size(); ++i) {
    const int j = std::clamp(static_cast<int>(std::floor(s[i] / far * k)), 0, k - 1);
    sum[j] += model.vertices.row(part[i]).transpose();
    ++count[j];
  }
  split->bone = b;
  split->centers.resize(k);
  for (int j = 0; j < k; ++j)
    split->centers[j] = count[j] > 0 ? Eigen::Vector3d(sum[j] / count[j])
                                     : Eigen::Vector3d(bone.head + d * (far * (j + 0.5) / k));
  split->joints.assign(1, bone.head);
  for (int j = 1; j < k; ++j) split->joints.push_back(0.5 * (split->centers[j - 1] + split->centers[j]));
  Eigen::Vector3d tail = 2 * split->centers[k - 1] - split->joints.back();
  // A last centroid at (or behind) its head: a section's length along the edge instead.
  if (!((tail - split->joints.back()).dot(d) > 1e-9 * far)) tail = split->joints.back() + d * (far / k);
  split->joints.push_back(tail);
  for (int j = 0; j < k; ++j)
    if (!((split->joints[j + 1] - split->joints[j]).norm() > 1e-12)) return false;
  return true;
}

}  // namespace

nlohmann::json SkeletonHistory::to_json() const {
  return {{"end_extent", end_extent}, {"jointed", jointed}};
}

SkeletonHistory SkeletonHistory::from_json(const nlohmann::json& j) {
  SkeletonHistory h;
  try {
    if (j.contains("end_extent")) h.end_extent = j.at("end_extent").get<std::map<std::string, double>>();
    if (j.contains("jointed")) h.jointed = j.at("jointed").get<std::set<std::string>>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("the skeleton history is damaged (") + e.what() + ")");
  }
  for (const auto& [name, extent] : h.end_extent)
    if (!std::isfinite(extent) || extent < 0)
      throw InputError("the skeleton history has a bad extent for bone '" + name + "'");
  return h;
}

std::vector<int> end_bones(const Skeleton& skeleton) {
  std::vector<int> children(skeleton.size(), 0);
  for (const Bone& b : skeleton.bones)
    if (b.parent >= 0) ++children[b.parent];
  std::vector<int> out;
  for (int b = 1; b < skeleton.size(); ++b)
    if (children[b] == 0) out.push_back(b);
  return out;
}

double end_part_extent(const ArticulatedModel& model, int b) {
  if (b < 0 || b >= model.skeleton.size()) throw InputError("the bone is out of range");
  return part_extent(model, b, dominated_vertices(model.weights)[b]);
}

SkeletonEdit grow_skeleton(const ArticulatedModel& model, SkeletonHistory* history,
                           const SkeletonUpdateOptions& options) {
  options.Check();
  model.Check();
  if (history == nullptr) throw InputError("skeleton growth needs the history of the end parts");
  const std::vector<std::vector<int>> parts = dominated_vertices(model.weights);
  const std::vector<int> leaves = end_bones(model.skeleton);
  const std::set<int> leaf_set(leaves.begin(), leaves.end());
  std::set<int> grow;
  for (int b : leaves) {
    const double extent = part_extent(model, b, parts[b]);
    const std::string& name = model.skeleton.bones[b].name;
    auto it = history->end_extent.find(name);
    if (it == history->end_extent.end() || !(it->second > 0)) {
      if (extent > 0) history->end_extent[name] = extent;  // first seen: its initial extent
      continue;
    }
    if (extent > options.growth_factor * it->second) grow.insert(b);
  }
  if (options.symmetric) {
    const std::vector<int> mirror = mirror_bones(model);
    for (int b : std::set<int>(grow))
      if (mirror[b] >= 0 && leaf_set.count(mirror[b])) grow.insert(mirror[b]);
  }
  const int k = options.growth_sections;
  std::vector<BoneSplit> splits;
  int bones = model.skeleton.size();
  if (k >= 2)
    for (int b : grow) {
      if (bones + (k - 1) > options.max_bones) break;
      BoneSplit s;
      if (!sections_of(model, b, parts[b], k, &s)) continue;
      splits.push_back(s);
      bones += k - 1;
    }
  SkeletonEdit edit;
  if (splits.empty()) {
    edit.model = model;
    edit.origin.resize(model.skeleton.size());
    for (int b = 0; b < model.skeleton.size(); ++b) edit.origin[b] = b;
  } else {
    edit = split_bones(model, splits, options);
    for (std::string& line : edit.changes) line = "grew: " + line;
  }
  // New leaves get their initial extent now; bones that are no longer leaves drop out.
  const std::vector<std::vector<int>> new_parts = dominated_vertices(edit.model.weights);
  std::map<std::string, double> kept;
  for (int b : end_bones(edit.model.skeleton)) {
    const std::string& name = edit.model.skeleton.bones[b].name;
    auto it = history->end_extent.find(name);
    const bool grown = edit.origin[b] < 0;
    if (it != history->end_extent.end() && it->second > 0 && !grown) {
      kept[name] = it->second;
    } else {
      const double extent = part_extent(edit.model, b, new_parts[b]);
      if (extent > 0) kept[name] = extent;
    }
  }
  history->end_extent = kept;
  return edit;
}

}  // namespace s3o
