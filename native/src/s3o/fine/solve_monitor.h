// Progress and cancel inside a Ceres solve: an IterationCallback that reports at most
// every quarter second and aborts the solve once the user cancels, so that a solve of the
// fine phase never runs on for more than one iteration after a cancel. The caller throws
// Cancelled after Solve() returns (throwing through Ceres would leave it half-done).
#pragma once

#include <chrono>
#include <string>

#include <ceres/iteration_callback.h>
#include <ceres/solver.h>

#include "s3o/core/progress.h"

namespace s3o {

// Reports `phase` with a fraction between begin and end; calls report() at most every
// `interval` seconds (report() is cheap, a person's progress bar need not see more).
class ProgressClock {
 public:
  ProgressClock(const Progress& progress, std::string phase, double interval = 0.25)
      : progress_(progress), phase_(std::move(phase)), interval_(interval) {}
  // Reports when the interval has passed (or `force`); always checks for a cancel.
  void tick(double fraction, const std::string& message, bool force = false);
  const Progress& progress() const { return progress_; }
  const std::string& phase() const { return phase_; }

 private:
  const Progress& progress_;
  std::string phase_;
  double interval_;
  std::chrono::steady_clock::time_point last_{};
  bool started_ = false;
};

class SolveMonitor final : public ceres::IterationCallback {
 public:
  // The solve spans [begin, end] of the phase's fraction; iterations are counted against
  // max_iterations for the bar.
  SolveMonitor(ProgressClock* clock, double begin, double end, int max_iterations,
               std::string message);
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override;
  bool cancelled() const { return cancelled_; }

 private:
  ProgressClock* clock_;
  double begin_, end_;
  int max_iterations_;
  std::string message_;
  bool cancelled_ = false;
};

// Runs the solve with the monitor attached (added to options.callbacks) and throws
// Cancelled when it was cancelled. Returns the summary.
ceres::Solver::Summary solve_monitored(ceres::Solver::Options options, ceres::Problem* problem,
                                       ProgressClock* clock, double begin, double end,
                                       const std::string& message);

}  // namespace s3o
