#include "s3o/skeleton_update/refinement.h"

#include <algorithm>
#include <cstdio>
#include <numeric>

#include "s3o/core/error.h"

namespace s3o {

namespace {

SkeletonEdit unchanged(const ArticulatedModel& model) {
  SkeletonEdit edit;
  edit.model = model;
  edit.origin.resize(model.skeleton.size());
  std::iota(edit.origin.begin(), edit.origin.end(), 0);
  return edit;
}

int find_root(std::vector<int>& up, int b) {
  while (up[b] != b) b = up[b] = up[up[b]];
  return b;
}

}  // namespace

std::vector<uint8_t> merge_edges(const ArticulatedModel& model,
                                 const std::vector<EdgeAgreement>& agreement,
                                 const SkeletonUpdateOptions& options) {
  const int B = model.skeleton.size();
  if (static_cast<int>(agreement.size()) != std::max(0, B - 1))
    throw InputError("the bones' motion agreement is for another skeleton");
  auto has_evidence = [&](const EdgeAgreement& e) { return e.frames >= options.min_evidence_frames; };
  auto qualifies = [&](const EdgeAgreement& e) {
    return has_evidence(e) && e.similarity > options.merge_threshold;
  };
  const std::vector<int> mirror = mirror_bones(model);
  std::vector<uint8_t> out(agreement.size(), 0);
  for (size_t i = 0; i < agreement.size(); ++i) {
    const EdgeAgreement& e = agreement[i];
    bool ok = qualifies(e);
    if (options.symmetric) {
      // The mirrored edge: the child's mirror hanging from the parent's mirror (or from the
      // parent itself when that is on the plane of symmetry).
      const int mc = mirror[e.child];
      const int mp = mirror[e.parent] >= 0 ? mirror[e.parent] : e.parent;
      if (mc > 0 && mc != e.child && model.skeleton.bones[mc].parent == mp) {
        const EdgeAgreement& m = agreement[mc - 1];
        // The two sides witness one joint, so both sides' frames are pooled and judged
        // together: a side seen in few frames (the far leg, mostly hidden) counts for few,
        // and a side that clearly bends vetoes a merge that the other side barely allows.
        std::vector<double> both = e.cosines, weights;
        both.insert(both.end(), m.cosines.begin(), m.cosines.end());
        for (const EdgeAgreement* side : {&e, &m}) {  // an agreement made by hand may have no weights
          if (side->weights.size() == side->cosines.size())
            weights.insert(weights.end(), side->weights.begin(), side->weights.end());
          else
            weights.insert(weights.end(), side->cosines.size(), 1.0);
        }
        ok = qualifies(agreement_of(std::move(both), options.merge_quantile, std::move(weights)));
      }
    }
    out[i] = ok;
  }
  return out;
}

SkeletonEdit merge_bones(const ArticulatedModel& model, const MotionEvidence& evidence,
                         const SkeletonUpdateOptions& options) {
  options.Check();
  model.Check();
  const int B = model.skeleton.size();
  if (B < 2) return unchanged(model);
  const std::vector<EdgeAgreement> agreement = edge_agreement(model, evidence, options);
  const std::vector<uint8_t> accepted = merge_edges(model, agreement, options);
  std::vector<int> up(B);
  std::iota(up.begin(), up.end(), 0);
  bool any = false;
  for (int c = 1; c < B; ++c)
    if (accepted[c - 1]) {
      // The parent has the lower index; keep the lowest index as each group's name, which
      // is its topmost bone since groups are connected and parents come first.
      const int a = find_root(up, model.skeleton.bones[c].parent), b = find_root(up, c);
      up[std::max(a, b)] = std::min(a, b);
      any = true;
    }
  if (!any) return unchanged(model);
  std::vector<int> group(B);
  for (int b = 0; b < B; ++b) group[b] = find_root(up, b);
  return merge_groups(model, group, options);
}

SkeletonEdit create_joints(const ArticulatedModel& model, const MotionEvidence& evidence,
                           const SkeletonUpdateOptions& options, const std::vector<uint8_t>& skip) {
  options.Check();
  model.Check();
  const int B = model.skeleton.size();
  if (evidence.num_bones() != B) throw InputError("the motion evidence is for another skeleton");
  if (!skip.empty() && static_cast<int>(skip.size()) != B)
    throw InputError("the bones to leave alone must be given for every bone");
  const std::vector<LengthVariation> var = length_variation(evidence, options);
  auto measured = [&](int b) { return var[b].frames >= options.min_evidence_frames; };
  const std::vector<int> mirror = mirror_bones(model);
  std::vector<std::pair<double, int>> candidates;
  for (int b = 0; b < B; ++b) {
    if (!skip.empty() && skip[b]) continue;
    double v = measured(b) ? var[b].variation : 0.0;
    if (options.symmetric && mirror[b] >= 0 && measured(mirror[b]) &&
        (skip.empty() || !skip[mirror[b]]))
      v = std::max(v, var[mirror[b]].variation);
    if (v > options.length_threshold) candidates.push_back({-v, b});
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<BoneSplit> splits;
  std::vector<double> amount(B, 0);
  int bones = B;
  const double shortest = options.min_section_length * skeleton_extent(model.skeleton);
  for (const auto& [neg, b] : candidates) {
    if (bones + 1 > options.max_bones) break;
    const Bone& bone = model.skeleton.bones[b];
    const double length = (bone.tail - bone.head).norm();
    if (!(length > 1e-12) || 0.5 * length < shortest) continue;
    splits.push_back({b, {bone.head, 0.5 * (bone.head + bone.tail), bone.tail}, {}});
    amount[b] = -neg;
    ++bones;
  }
  if (splits.empty()) return unchanged(model);
  // split_bones() reports in bone order.
  std::sort(splits.begin(), splits.end(),
            [](const BoneSplit& a, const BoneSplit& b) { return a.bone < b.bone; });
  SkeletonEdit edit = split_bones(model, splits, options);
  for (size_t i = 0; i < edit.changes.size() && i < splits.size(); ++i) {
    char line[96];
    std::snprintf(line, sizeof line, " (length varies by %.0f%%)", 100 * amount[splits[i].bone]);
    edit.changes[i] = "new joint: " + edit.changes[i] + line;
  }
  return edit;
}

}  // namespace s3o
