// Composes a point term (a residual of camera-space points) with the posing of each
// point (articulation/vertex_posing.h) into one Ceres autodiff cost function whose
// parameters are the motion and shape blocks themselves. Every energy term is a point
// term, so each is tested alone and the composition once.
//
// A point term is a functor
//   struct Term {
//     static constexpr int kNumPoints;      // camera-space points it reads
//     static constexpr int kNumResiduals;
//     static constexpr bool kUsesFocal;     // whether it reads the focal-length block
//     template <typename T>
//     bool operator()(const T* focal, const T* const* points, T* residuals) const;
//   };
// (focal is null when kUsesFocal is false).
//
// Parameter blocks (owned by the caller, e.g. a controller's FramePose per frame and a
// row-major N x 3 canonical vertex array): the focal length (1), then per point its
// frame's root translation (3), the rotations of its bones (3 each) and its canonical
// vertex (3), each block listed once however many points share it. Hold a block constant
// with problem.SetParameterBlockConstant (e.g. the shape during the warm-up); the autodiff
// then skips it.
//
// This is the reference: simple, and the autodiff runs through the whole kinematic chain
// of every point (tens of microseconds per block). pose_cache.h gives the same blocks,
// residuals and derivatives some 50 times faster; use that one in the fine phase.
#pragma once

#include <array>
#include <vector>

#include <ceres/dynamic_autodiff_cost_function.h>

#include "s3o/articulation/vertex_posing.h"
#include "s3o/core/error.h"
#include "s3o/energies/residual_block.h"

namespace s3o {

// Where a camera-space point comes from.
struct PosedPoint {
  // Not copied (a residual per edge and frame adds up): like the parameter blocks, it
  // must outlive the residual. Keep the vertex_posings() vector alive with the problem.
  const VertexPosing* posing = nullptr;
  double* translation = nullptr;  // the frame's root translation, FramePose::translation_block()
  double* rotations = nullptr;    // the frame's B x 3 rotations, FramePose::rotations.data()
  double* vertex = nullptr;       // the canonical position (3)
};

// Derivative directions per autodiff pass; a leg vertex has about 20-30 parameters.
constexpr int kPosedStride = 8;

template <class Term>
class PosedTermFunctor {
 public:
  PosedTermFunctor(const Term& term, const std::array<PosedPoint, Term::kNumPoints>& points,
                   double* focal, std::vector<double*>* blocks, std::vector<int>* sizes)
      : term_(term) {
    ParameterSlots slots(blocks, sizes);
    if (Term::kUsesFocal) focal_slot_ = slots.slot(focal, 1);
    for (int k = 0; k < Term::kNumPoints; ++k) {
      const PosedPoint& p = points[k];
      if (p.posing == nullptr) throw InputError("a residual's point has no posing");
      posing_[k] = p.posing;
      translation_slot_[k] = slots.slot(p.translation, 3);
      for (int b : p.posing->bones()) rotation_slots_[k].push_back(slots.slot(p.rotations + 3 * b, 3));
      vertex_slot_[k] = slots.slot(p.vertex, 3);
    }
  }

  template <typename T>
  bool operator()(T const* const* p, T* residuals) const {
    T points[Term::kNumPoints][3];
    const T* pointers[Term::kNumPoints];
    std::vector<const T*> rotations;
    for (int k = 0; k < Term::kNumPoints; ++k) {
      rotations.resize(rotation_slots_[k].size());
      for (size_t m = 0; m < rotations.size(); ++m) rotations[m] = p[rotation_slots_[k][m]];
      (*posing_[k])(p[translation_slot_[k]], rotations.data(), p[vertex_slot_[k]], points[k]);
      pointers[k] = points[k];
    }
    return term_(Term::kUsesFocal ? p[focal_slot_] : static_cast<const T*>(nullptr), pointers,
                 residuals);
  }

 private:
  Term term_;
  int focal_slot_ = -1;
  std::array<const VertexPosing*, Term::kNumPoints> posing_{};
  std::array<int, Term::kNumPoints> translation_slot_{};
  std::array<std::vector<int>, Term::kNumPoints> rotation_slots_;
  std::array<int, Term::kNumPoints> vertex_slot_{};
};

// The residual block of `term` on posed points. Throws InputError for a missing block.
template <class Term>
ResidualBlock make_posed_residual(const Term& term,
                                  const std::array<PosedPoint, Term::kNumPoints>& points,
                                  double* focal) {
  ResidualBlock block;
  std::vector<int> sizes;
  auto* functor = new PosedTermFunctor<Term>(term, points, focal, &block.parameters, &sizes);
  auto* cost = new ceres::DynamicAutoDiffCostFunction<PosedTermFunctor<Term>, kPosedStride>(functor);
  block.cost.reset(cost);  // owns the functor
  for (int s : sizes) cost->AddParameterBlock(s);
  cost->SetNumResiduals(Term::kNumResiduals);
  return block;
}

// A point term on points that are parameters themselves (3 each, after the focal length
// when the term uses it): for tests, and for terms on points the caller poses itself.
template <class Term>
class PointTermFunctor {
 public:
  explicit PointTermFunctor(const Term& term) : term_(term) {}
  template <typename T>
  bool operator()(T const* const* p, T* residuals) const {
    const int first = Term::kUsesFocal ? 1 : 0;
    const T* points[Term::kNumPoints];
    for (int k = 0; k < Term::kNumPoints; ++k) points[k] = p[first + k];
    return term_(Term::kUsesFocal ? p[0] : static_cast<const T*>(nullptr), points, residuals);
  }

 private:
  Term term_;
};

template <class Term>
ResidualBlock make_point_residual(const Term& term,
                                  const std::array<double*, Term::kNumPoints>& points,
                                  double* focal) {
  ResidualBlock block;
  auto* cost = new ceres::DynamicAutoDiffCostFunction<PointTermFunctor<Term>, 4>(
      new PointTermFunctor<Term>(term));
  block.cost.reset(cost);
  if (Term::kUsesFocal) {
    cost->AddParameterBlock(1);
    block.parameters.push_back(focal);
  }
  for (double* p : points) {
    cost->AddParameterBlock(3);
    block.parameters.push_back(p);
  }
  cost->SetNumResiduals(Term::kNumResiduals);
  return block;
}

}  // namespace s3o
