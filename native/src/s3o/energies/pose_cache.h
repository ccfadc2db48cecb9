// The fast path for posed residuals: the kinematics of every frame (G_b and its
// derivatives, articulation/frame_kinematics.h) computed once per Ceres evaluation in an
// ceres::EvaluationCallback, and cost functions that chain a point term's derivatives
// (autodiff on the points only: 3 per point) with the posed vertices' analytic Jacobians.
// Same parameter blocks, residuals and derivatives as make_posed_residual (the autodiff
// reference, posed_residual.h), at a small fraction of the cost; the test checks both
// against each other and against central differences.
//
// Use: one PoseCache for the problem, set as ceres::Problem::Options::evaluation_callback
// (the cache must outlive the problem); Ceres then calls PrepareForEvaluation before every
// evaluation with the user's blocks holding the point being evaluated. Outside a solve
// (or after changing blocks by hand) call update() before evaluating a cost directly.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include <ceres/cost_function.h>
#include <ceres/evaluation_callback.h>
#include <ceres/jet.h>

#include "s3o/articulation/frame_kinematics.h"
#include "s3o/articulation/kinematics.h"
#include "s3o/core/error.h"
#include "s3o/energies/residual_block.h"

namespace s3o {

class PoseCache final : public ceres::EvaluationCallback {
 public:
  // poses: the frames' motion blocks (owned by the caller, kept at stable addresses).
  // Throws Error for an invalid skeleton, InputError for a pose of another bone count.
  PoseCache(const Skeleton& skeleton, std::vector<FramePose*> poses);

  void PrepareForEvaluation(bool evaluate_jacobians, bool new_evaluation_point) override;
  // Recomputes every frame's kinematics from the blocks' current values (OpenCV threads;
  // each frame is independent, so the result does not depend on their number).
  void update();

  int num_frames() const { return static_cast<int>(poses_.size()); }
  FramePose& pose(int t) const { return *poses_[t]; }
  const FrameKinematics& frame(int t) const { return kinematics_[t]; }
  const Skeleton& skeleton() const { return skeleton_; }

 private:
  Skeleton skeleton_;
  std::vector<FramePose*> poses_;
  std::vector<FrameKinematics> kinematics_;
};

// A posed point of the fast path: vertex `vertex` (canonical block, 3) posed in frame `frame`.
struct CachedPoint {
  int frame = 0;
  const VertexPosing* posing = nullptr;  // not copied: must outlive the residual

  double* vertex = nullptr;
};

template <class Term>
class CachedPosedCost final : public ceres::CostFunction {
 public:
  static constexpr int kFocal = Term::kUsesFocal ? 1 : 0;
  static constexpr int kJetSize = 3 * Term::kNumPoints + kFocal;
  using Jet = ceres::Jet<double, kJetSize>;

  CachedPosedCost(const Term& term, std::shared_ptr<const PoseCache> cache,
                  const std::array<CachedPoint, Term::kNumPoints>& points, double* focal,
                  std::vector<double*>* blocks)
      : term_(term), cache_(std::move(cache)) {
    if (!cache_) throw InputError("a cached residual needs its pose cache");
    ParameterSlots slots(blocks, mutable_parameter_block_sizes());
    if (Term::kUsesFocal) focal_slot_ = slots.slot(focal, 1);
    for (int k = 0; k < Term::kNumPoints; ++k) {
      const CachedPoint& p = points[k];
      if (p.posing == nullptr) throw InputError("a residual's point has no posing");
      if (p.frame < 0 || p.frame >= cache_->num_frames())
        throw InputError("a residual's frame is not in the pose cache");
      frame_[k] = p.frame;
      posing_[k] = p.posing;
      FramePose& pose = cache_->pose(p.frame);
      translation_slot_[k] = slots.slot(pose.translation_block(), 3);
      for (int b : p.posing->bones()) rotation_slots_[k].push_back(slots.slot(pose.rotation_block(b), 3));
      vertex_slot_[k] = slots.slot(p.vertex, 3);
    }
    set_num_residuals(Term::kNumResiduals);
  }

  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    constexpr int K = Term::kNumPoints, R = Term::kNumResiduals;
    double X[K][3], dx[K][9];
    // dX/d(rotations) per point: on the stack for chains of up to kChain bones.
    constexpr int kChain = 32;
    double stack[K][9 * kChain];
    std::array<std::vector<double>, K> heap;
    double* drot[K];
    for (int k = 0; k < K; ++k) {
      drot[k] = stack[k];
      if (jacobians && posing_[k]->num_bones() > kChain) {
        heap[k].resize(9 * posing_[k]->num_bones());
        drot[k] = heap[k].data();
      }
      pose_vertex(*posing_[k], cache_->frame(frame_[k]), p[vertex_slot_[k]], X[k],
                  jacobians ? drot[k] : nullptr, jacobians ? dx[k] : nullptr);
    }
    if (!jacobians) {
      const double* focal = Term::kUsesFocal ? p[focal_slot_] : nullptr;
      const double* points[K];
      for (int k = 0; k < K; ++k) points[k] = X[k];
      return term_(focal, points, residuals);
    }
    // The term's derivatives with respect to the focal length and the points.
    Jet f[1], XJ[K][3], r[R];
    if (Term::kUsesFocal) f[0] = Jet(p[focal_slot_][0], 0);
    const Jet* points[K];
    for (int k = 0; k < K; ++k) {
      for (int i = 0; i < 3; ++i) XJ[k][i] = Jet(X[k][i], kFocal + 3 * k + i);
      points[k] = XJ[k];
    }
    if (!term_(Term::kUsesFocal ? f : static_cast<const Jet*>(nullptr), points, r)) return false;
    for (int j = 0; j < R; ++j) residuals[j] = r[j].a;
    const int nblocks = static_cast<int>(parameter_block_sizes().size());
    for (int b = 0; b < nblocks; ++b)
      if (jacobians[b])
        std::fill(jacobians[b], jacobians[b] + R * parameter_block_sizes()[b], 0.0);
    if (Term::kUsesFocal && jacobians[focal_slot_])
      for (int j = 0; j < R; ++j) jacobians[focal_slot_][j] += r[j].v[0];
    for (int k = 0; k < K; ++k) {
      // dr/dX_k (R x 3) times each block's dX_k/d(block) (3 x 3).
      auto add = [&](int slot, const double* M) {  // M row-major 3 x 3; null: identity
        double* J = jacobians[slot];
        if (!J) return;
        for (int j = 0; j < R; ++j)
          for (int c = 0; c < 3; ++c) {
            double s = 0;
            for (int i = 0; i < 3; ++i)
              s += r[j].v[kFocal + 3 * k + i] * (M ? M[3 * i + c] : (i == c ? 1.0 : 0.0));
            J[3 * j + c] += s;
          }
      };
      add(translation_slot_[k], nullptr);
      for (size_t m = 0; m < rotation_slots_[k].size(); ++m)
        add(rotation_slots_[k][m], drot[k] + 9 * m);
      add(vertex_slot_[k], dx[k]);
    }
    return true;
  }

 private:
  Term term_;
  std::shared_ptr<const PoseCache> cache_;
  int focal_slot_ = -1;
  std::array<int, Term::kNumPoints> frame_{};
  std::array<const VertexPosing*, Term::kNumPoints> posing_{};
  std::array<int, Term::kNumPoints> translation_slot_{};
  std::array<std::vector<int>, Term::kNumPoints> rotation_slots_;
  std::array<int, Term::kNumPoints> vertex_slot_{};
};

// The residual block of `term` on cached posed points; the cache must have been updated
// (by Ceres through the evaluation callback, or by update()) before it is evaluated.
template <class Term>
ResidualBlock make_cached_residual(const Term& term, std::shared_ptr<const PoseCache> cache,
                                   const std::array<CachedPoint, Term::kNumPoints>& points,
                                   double* focal) {
  ResidualBlock block;
  block.cost = std::make_unique<CachedPosedCost<Term>>(term, std::move(cache), points, focal,
                                                       &block.parameters);
  return block;
}

}  // namespace s3o
