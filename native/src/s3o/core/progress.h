// Progress reporting and cancellation for long work.
//
// Every phase takes a `const Progress&`. It calls `report(phase, fraction, message)` as it
// goes and `check()` at least twice a second, which throws Cancelled once the token is set.
// Both are safe to call from worker threads; the callback itself is serialised.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "s3o/core/error.h"

namespace s3o {

// Shared between the caller (who may cancel from any thread) and the work.
class CancelToken {
 public:
  void cancel() { cancelled_.store(true); }
  bool cancelled() const { return cancelled_.load(); }

 private:
  std::atomic<bool> cancelled_{false};
};

// phase: short name ("preprocess", "coarse", ...); fraction in [0, 1] of that phase;
// message: what is being done now, for a person.
using ProgressFn = std::function<void(const std::string& phase, double fraction,
                                      const std::string& message)>;

class Progress {
 public:
  Progress() = default;
  Progress(ProgressFn fn, std::shared_ptr<CancelToken> token)
      : fn_(std::move(fn)), token_(std::move(token)), mutex_(std::make_shared<std::mutex>()) {}

  // Throws Cancelled if the token has been set.
  void check() const {
    if (token_ && token_->cancelled()) throw Cancelled();
  }
  // Reports and checks for cancellation.
  void report(const std::string& phase, double fraction, const std::string& message) const {
    if (fn_) {
      std::lock_guard<std::mutex> lock(*mutex_);
      fn_(phase, fraction < 0 ? 0 : (fraction > 1 ? 1 : fraction), message);
    }
    check();
  }
  bool cancelled() const { return token_ && token_->cancelled(); }
  const std::shared_ptr<CancelToken>& token() const { return token_; }

  // A view of this progress that maps [0, 1] of a sub-step onto [begin, end] of the phase;
  // with `only_phase`, only that phase's reports (the others are steps with a bar of their
  // own, as the M-step's skeleton_update inside each lift's share of the fine phase).
  Progress sub(double begin, double end, const std::string& only_phase = "") const {
    Progress p = *this;
    if (fn_) {
      ProgressFn outer = fn_;
      p.fn_ = [outer, begin, end, only_phase](const std::string& phase, double f, const std::string& m) {
        outer(phase, only_phase.empty() || phase == only_phase ? begin + (end - begin) * f : f, m);
      };
    }
    return p;
  }

  // A view of this progress whose messages begin with `prefix`, to say which of two runs
  // of one phase is reporting (pipeline/phases.cc: the second lift's coarse model).
  Progress prefixed(const std::string& prefix) const {
    Progress p = *this;
    if (fn_) {
      ProgressFn outer = fn_;
      p.fn_ = [outer, prefix](const std::string& phase, double f, const std::string& m) {
        outer(phase, f, prefix + m);
      };
    }
    return p;
  }

 private:
  ProgressFn fn_;
  std::shared_ptr<CancelToken> token_;
  std::shared_ptr<std::mutex> mutex_ = std::make_shared<std::mutex>();
};

// Which reports a plain log (the CLI's output to a pipe or a file) prints: a phase's first,
// one every 10 points, its end, and a phase begun again (its percentage falling by 10 points
// or more, as when the fine phase builds the second lift's coarse model).
class ProgressLog {
 public:
  bool take(const std::string& phase, int percent) {
    const bool show = phase != phase_ || percent >= percent_ + 10 || percent <= percent_ - 10 ||
                      (percent == 100 && percent_ < 100);
    if (show) phase_ = phase, percent_ = percent;
    return show;
  }

 private:
  std::string phase_;
  int percent_ = -100;
};

}  // namespace s3o
