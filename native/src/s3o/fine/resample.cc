#include "s3o/fine/resample.h"

#include "s3o/core/error.h"

namespace s3o {

void ResampleOptions::Check() const {
  require(target_vertices == 0 || target_vertices >= 20,
          "resample.target_vertices must be 0 (keep the count) or at least 20");
  remesh.Check();
  skinning.Check();
}

namespace {

void resample_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const GaussianBones& gaussians,
                   const ResampleOptions& options, Eigen::MatrixXd* V_out, Eigen::MatrixXi* F_out,
                   Eigen::MatrixXd* W_out) {
  options.Check();
  const int target = options.target_vertices > 0 ? options.target_vertices : static_cast<int>(V.rows());
  remesh(V, F, std::max(20, target), *V_out, *F_out, options.remesh);
  *W_out = skinning_weights(*V_out, gaussians, options.skinning);
}

}  // namespace

ArticulatedModel resample_model(const ArticulatedModel& model, const ResampleOptions& options) {
  model.Check();
  ArticulatedModel out = model;
  resample_mesh(model.vertices, model.faces, model.gaussians, options, &out.vertices, &out.faces, &out.weights);
  out.Check();
  return out;
}

void resample_state(FitState& state, const ResampleOptions& options, double rigidity_lambda) {
  Eigen::MatrixXd V, W;
  Eigen::MatrixXi F;
  resample_mesh(Eigen::MatrixXd(state.vertices), state.faces, state.gaussians, options, &V, &F, &W);
  state.vertices = V;
  state.reference = V;
  state.faces = F;
  state.weights = W;
  state.refresh(rigidity_lambda);
}

}  // namespace s3o
