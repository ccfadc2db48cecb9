#include "s3o/fine/solve_monitor.h"

#include <algorithm>

#include <ceres/problem.h>

namespace s3o {

void ProgressClock::tick(double fraction, const std::string& message, bool force) {
  const auto now = std::chrono::steady_clock::now();
  if (force || !started_ || std::chrono::duration<double>(now - last_).count() >= interval_) {
    started_ = true;
    last_ = now;
    progress_.report(phase_, fraction, message);  // also checks
  } else {
    progress_.check();
  }
}

SolveMonitor::SolveMonitor(ProgressClock* clock, double begin, double end, int max_iterations,
                           std::string message)
    : clock_(clock), begin_(begin), end_(end), max_iterations_(std::max(1, max_iterations)),
      message_(std::move(message)) {}

ceres::CallbackReturnType SolveMonitor::operator()(const ceres::IterationSummary& summary) {
  if (clock_ == nullptr) return ceres::SOLVER_CONTINUE;
  if (clock_->progress().cancelled()) {
    cancelled_ = true;
    return ceres::SOLVER_ABORT;
  }
  const double f = std::min(1.0, static_cast<double>(summary.iteration) / max_iterations_);
  try {
    clock_->tick(begin_ + (end_ - begin_) * f, message_);
  } catch (const Cancelled&) {
    cancelled_ = true;
    return ceres::SOLVER_ABORT;
  }
  return ceres::SOLVER_CONTINUE;
}

ceres::Solver::Summary solve_monitored(ceres::Solver::Options options, ceres::Problem* problem,
                                       ProgressClock* clock, double begin, double end,
                                       const std::string& message) {
  if (clock) clock->tick(begin, message);
  SolveMonitor monitor(clock, begin, end, options.max_num_iterations, message);
  options.callbacks.push_back(&monitor);
  options.update_state_every_iteration = false;
  ceres::Solver::Summary summary;
  ceres::Solve(options, problem, &summary);
  if (monitor.cancelled()) throw Cancelled();
  return summary;
}

}  // namespace s3o
