// The user's correcting strokes (segmentation.h MaskStroke) as JSON, the one format the
// CLI's --strokes file, the Python module's strokes= and the add-on share: a list, or an
// object {"strokes": [...]}, of
//   {"frame": 12, "points": [[x, y], ...], "foreground": true, "radius": 5}
// with frame 0-based, points in original pixels (at least one; a single point is a dot),
// foreground false for a background stroke (default true) and radius in original pixels
// (default 5). Checking them against the footage (frames that exist, points inside the
// frame) is SegmentationOptions::CheckAgainst's.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "s3o/segmentation/segmentation.h"

namespace s3o {

// Throws InputError naming `source` (a file name, or "strokes") and the stroke at fault.
std::vector<MaskStroke> strokes_from_json(const nlohmann::json& j, const std::string& source);

// The strokes of a JSON file; InputError naming the file when it cannot be read or parsed.
std::vector<MaskStroke> read_strokes(const std::string& path);

// The same JSON back (a list), as strokes_from_json reads it.
nlohmann::json strokes_to_json(const std::vector<MaskStroke>& strokes);

}  // namespace s3o
