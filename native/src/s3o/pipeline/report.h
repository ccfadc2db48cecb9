// What a phase tells its caller and leaves for people to look at.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "s3o/pipeline/preprocess.h"

namespace s3o {

// Frames, sizes, fps, cache entry, timing and flow reliability of a preprocessing run.
nlohmann::json preprocess_summary(const Preprocessed& p);

// Writes `preprocess.json` (the summary) and `debug/` pictures (frame, mask outline and
// flow colour of a few frames) into `out`, atomically.
void write_preprocess_report(const std::string& out, const Preprocessed& p);

}  // namespace s3o
