#include "s3o/skeleton_update/motion_transfer.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <string>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/core/utility.hpp>

#include "s3o/articulation/skinning.h"
#include "s3o/articulation/vertex_posing.h"
#include "s3o/core/error.h"
#include "s3o/energies/pose_cache.h"

namespace s3o {

namespace {

Eigen::Vector3d angle_axis(const Eigen::Matrix3d& R) {
  Eigen::Vector3d aa;
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(R.data()), aa.data());
  return aa;
}

// Bounding-box diagonal of all frames' vertices (0 when there are none).
double frames_extent(const std::vector<Eigen::MatrixXd>& frames) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  bool any = false;
  for (const Eigen::MatrixXd& P : frames)
    if (P.rows() > 0) {
      lo = lo.cwiseMin(P.colwise().minCoeff().transpose());
      hi = hi.cwiseMax(P.colwise().maxCoeff().transpose());
      any = true;
    }
  return any ? (hi - lo).norm() : 0.0;
}

// A posed vertex against its target position (3 residuals, camera units).
struct TargetTerm {
  static constexpr int kNumPoints = 1;
  static constexpr int kNumResiduals = 3;
  static constexpr bool kUsesFocal = false;
  Eigen::Vector3d target;
  template <typename T>
  bool operator()(const T* /*focal*/, const T* const* X, T* r) const {
    for (int i = 0; i < 3; ++i) r[i] = X[0][i] - T(target[i]);
    return true;
  }
};

// About `budget` vertices spread over the bones: the same number from each bone's
// dominated vertices (evenly along their index order), so that every bone is held.
std::vector<int> spread_vertices(const Eigen::MatrixXd& W, int budget) {
  const int B = static_cast<int>(W.cols());
  std::vector<std::vector<int>> by_bone(B);
  const std::vector<int> dom = dominant_bones(W);
  for (int n = 0; n < static_cast<int>(dom.size()); ++n) by_bone[dom[n]].push_back(n);
  const int quota = std::max(4, budget / std::max(1, B));
  std::vector<int> out;
  for (const auto& list : by_bone) {
    const int m = static_cast<int>(list.size());
    if (m <= quota) {
      out.insert(out.end(), list.begin(), list.end());
      continue;
    }
    for (int i = 0; i < quota; ++i)
      out.push_back(list[static_cast<int>((i + 0.5) * m / quota)]);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace

std::vector<FramePose> transfer_motion(const Skeleton& old_skeleton,
                                       const std::vector<FramePose>& old_poses,
                                       const Skeleton& new_skeleton,
                                       const std::vector<int>& source) {
  old_skeleton.Check();
  new_skeleton.Check();
  const int B_old = old_skeleton.size(), B_new = new_skeleton.size();
  if (static_cast<int>(source.size()) != B_new)
    throw InputError("the motion transfer needs one source bone per new bone");
  for (int s : source)
    if (s < 0 || s >= B_old) throw InputError("a source bone of the motion transfer is out of range");
  std::vector<FramePose> out;
  out.reserve(old_poses.size());
  for (const FramePose& pose : old_poses) {
    const std::vector<Eigen::Matrix4d> G = bone_transforms(old_skeleton, pose);
    FramePose p(B_new);
    // The root takes its source's whole transform (a root is free in SE(3)).
    const Eigen::Matrix4d& G0 = G[source[0]];
    p.translation = G0.block<3, 1>(0, 3);
    p.rotations.row(0) = angle_axis(G0.block<3, 3>(0, 0)).transpose();
    for (int b = 1; b < B_new; ++b) {
      const Eigen::Matrix3d Rp = G[source[new_skeleton.bones[b].parent]].block<3, 3>(0, 0);
      const Eigen::Matrix3d Rb = G[source[b]].block<3, 3>(0, 0);
      p.rotations.row(b) = angle_axis(Rp.transpose() * Rb).transpose();
    }
    out.push_back(std::move(p));
  }
  return out;
}

PoseChange pose_change(const std::vector<Eigen::MatrixXd>& posed,
                       const std::vector<Eigen::MatrixXd>& target) {
  if (posed.size() != target.size())
    throw InputError("the posed meshes to compare have different frame counts");
  const double extent = frames_extent(target);
  double worst = 0, sum = 0;
  long count = 0;
  for (size_t t = 0; t < posed.size(); ++t) {
    if (posed[t].rows() != target[t].rows() || posed[t].cols() != target[t].cols())
      throw InputError("the posed meshes to compare have different vertex counts");
    if (posed[t].rows() == 0) continue;
    const Eigen::VectorXd d = (posed[t] - target[t]).rowwise().norm();
    worst = std::max(worst, d.maxCoeff());
    sum += d.squaredNorm();
    count += d.size();
  }
  PoseChange c;
  if (extent > 0 && count > 0) {
    c.max = worst / extent;
    c.rms = std::sqrt(sum / count) / extent;
  }
  return c;
}

std::vector<Eigen::MatrixXd> posed_frames(const ArticulatedModel& model) {
  std::vector<Eigen::MatrixXd> out(model.num_frames());
  for (int t = 0; t < model.num_frames(); ++t) out[t] = posed_vertices(model, t);
  return out;
}

std::vector<FramePose> refit_motion(const ArticulatedModel& model,
                                    const std::vector<Eigen::MatrixXd>& target,
                                    const SkeletonUpdateOptions& options,
                                    const Progress& progress) {
  options.Check();
  model.Check();
  const int T = model.num_frames(), N = model.num_vertices();
  if (static_cast<int>(target.size()) != T)
    throw InputError("the posed meshes to refit the motion to have another frame count");
  for (const Eigen::MatrixXd& P : target)
    if (P.rows() != N || P.cols() != 3 || !P.allFinite())
      throw InputError("the posed meshes to refit the motion to have another vertex count");
  std::vector<FramePose> poses = model.poses;
  if (T == 0) return poses;
  const double extent = frames_extent(target);
  if (!(extent > 0)) return poses;

  const std::vector<int> chosen = spread_vertices(model.weights, options.refit_max_vertices);
  const std::vector<SkinRow> skin = sparse_skin(model.weights);
  std::vector<VertexPosing> posing;
  posing.reserve(chosen.size());
  for (int n : chosen) posing.emplace_back(model.skeleton, skin[n]);
  RowMatrixX3d X = model.vertices;
  // A frame has 3 + 3 B parameters and every residual reaches its whole chain of bones, so
  // the normal equations are nearly dense: dense Cholesky is the fastest up to a few
  // hundred parameters (measured: twice as fast as sparse Cholesky at 40 bones).
  const ceres::LinearSolverType solver =
      model.skeleton.size() <= 64 ||
              !ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)
          ? ceres::DENSE_NORMAL_CHOLESKY
          : ceres::SPARSE_NORMAL_CHOLESKY;

  std::atomic<int> done{0};
  std::atomic<bool> failed{false};
  cv::parallel_for_(cv::Range(0, T), [&](const cv::Range& range) {
    for (int t = range.start; t < range.end; ++t) {
      if (progress.cancelled() || failed) return;
      try {
        const Eigen::MatrixXd P = posed_vertices(model, t);
        if ((P - target[t]).rowwise().norm().maxCoeff() <= 1e-9 * extent) {
          ++done;
          continue;
        }
        FramePose pose = poses[t];
        // The cache must outlive the problem that calls it back.
        auto cache = std::make_shared<PoseCache>(model.skeleton, std::vector<FramePose*>{&pose});
        ceres::Problem::Options problem_options;
        problem_options.evaluation_callback = cache.get();
        ceres::Problem problem(problem_options);
        for (size_t k = 0; k < chosen.size(); ++k) {
          const int n = chosen[k];
          double* x = X.data() + 3 * n;
          make_cached_residual(TargetTerm{target[t].row(n).transpose()}, cache,
                               {CachedPoint{0, &posing[k], x}}, nullptr)
              .add_to(&problem);
          problem.SetParameterBlockConstant(x);
        }
        ceres::Solver::Options solver_options;
        solver_options.max_num_iterations = options.refit_iterations;
        solver_options.linear_solver_type = solver;
        solver_options.num_threads = 1;
        solver_options.logging_type = ceres::SILENT;
        solver_options.function_tolerance = 1e-8;
        solver_options.gradient_tolerance = 1e-12;
        solver_options.parameter_tolerance = 1e-10;
        ceres::Solver::Summary summary;
        ceres::Solve(solver_options, &problem, &summary);
        const bool finite = pose.translation.allFinite() && pose.rotations.allFinite();
        if (summary.IsSolutionUsable() && finite && summary.final_cost <= summary.initial_cost)
          poses[t] = pose;
        const int d = ++done;
        if (d % 8 == 0)
          progress.report("skeleton_update", static_cast<double>(d) / T, "re-fitting the motion");
      } catch (const Cancelled&) {
        return;  // progress.check() below throws it again
      } catch (const std::exception&) {
        failed = true;  // thrown below, outside OpenCV's pool
      }
    }
  });
  progress.check();
  if (failed) throw Error("re-fitting the motion to the new skeleton failed");
  return poses;
}

}  // namespace s3o
