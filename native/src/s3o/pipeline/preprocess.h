// The preprocessing phase: footage and flow, cached on disk.
//
// The cache folder holds one entry per (input files, settings), so a second run with the
// same inputs reads the entry instead of computing it, and later phases find it there.
#pragma once

#include <map>
#include <string>

#include "s3o/core/progress.h"
#include "s3o/flow/flow.h"
#include "s3o/footage/footage.h"

namespace s3o {

struct PreprocessOptions {
  FootageOptions footage;
  FlowOptions flow;
  // Where cache entries live; empty = $XDG_CACHE_HOME/s3o or ~/.cache/s3o.
  std::string cache_dir;
  // Worker threads; 0 = all cores.
  int threads = 0;

  void Check() const;
};

struct Preprocessed {
  Footage footage;
  Flow flow;
  std::string cache_entry;  // the folder this was read from or written to
  bool from_cache = false;  // true when the entry existed and was reused
  double seconds = 0;       // wall time of this call
  // Wall time of each step of this call: read_s (footage), flow_s, write_s (the cache).
  std::map<std::string, double> timings;
};

// Loads the footage and computes the flow, or reads both from the cache entry of these
// inputs and settings when one exists. Writes a new entry atomically (temporary folder,
// then rename), so an interrupted run never leaves a half-written entry.
Preprocessed preprocess(const PreprocessOptions& options, const Progress& progress = {});

// The cache folder `options` resolve to, and the entry within it for these inputs.
std::string resolve_cache_dir(const std::string& cache_dir);
std::string preprocess_cache_entry(const PreprocessOptions& options);

}  // namespace s3o
