#include "s3o/segmentation/strokes.h"

#include <cmath>

#include "s3o/core/error.h"
#include "s3o/core/files.h"

namespace s3o {

namespace {

double finite_number(const nlohmann::json& v, const std::string& what) {
  if (!v.is_number()) throw InputError(what + " must be a number");
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw InputError(what + " must be a finite number");
  return x;
}

MaskStroke stroke_from_json(const nlohmann::json& s, const std::string& which) {
  if (!s.is_object())
    throw InputError(which + " must be an object with \"frame\" and \"points\"");
  for (const auto& [key, value] : s.items())
    if (key != "frame" && key != "points" && key != "foreground" && key != "radius")
      throw InputError(which + " has the unknown key \"" + key +
                       "\" (known: frame, points, foreground, radius)");
  MaskStroke out;
  if (!s.contains("frame") || !s["frame"].is_number_integer())
    throw InputError(which + " needs \"frame\", the frame's 0-based index");
  out.frame = s["frame"].get<int>();
  if (!s.contains("points") || !s["points"].is_array() || s["points"].empty())
    throw InputError(which + " needs \"points\", a list of [x, y] in pixels of the original frames");
  for (const auto& p : s["points"]) {
    if (!p.is_array() || p.size() != 2) throw InputError(which + " has a point that is not [x, y]");
    out.points.emplace_back(finite_number(p[0], which + "'s x"), finite_number(p[1], which + "'s y"));
  }
  if (s.contains("foreground")) {
    if (!s["foreground"].is_boolean())
      throw InputError(which + "'s \"foreground\" must be true (subject) or false (background)");
    out.foreground = s["foreground"].get<bool>();
  }
  if (s.contains("radius")) out.radius = finite_number(s["radius"], which + "'s radius");
  if (!(out.radius > 0)) throw InputError(which + " needs a positive radius");
  return out;
}

}  // namespace

std::vector<MaskStroke> strokes_from_json(const nlohmann::json& j, const std::string& source) {
  const nlohmann::json* list = &j;
  if (j.is_object()) {
    if (!j.contains("strokes"))
      throw InputError(source + ": give a list of strokes, or an object with \"strokes\"");
    list = &j["strokes"];
  }
  if (!list->is_array()) throw InputError(source + ": the strokes must be a list");
  std::vector<MaskStroke> out;
  for (size_t i = 0; i < list->size(); ++i)
    out.push_back(stroke_from_json((*list)[i], source + ": stroke " + std::to_string(i + 1)));
  return out;
}

std::vector<MaskStroke> read_strokes(const std::string& path) {
  const std::string text = read_text(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path + " is not JSON: " + e.what());
  }
  return strokes_from_json(j, path);
}

nlohmann::json strokes_to_json(const std::vector<MaskStroke>& strokes) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& s : strokes) {
    nlohmann::json points = nlohmann::json::array();
    for (const auto& p : s.points) points.push_back({p.x, p.y});
    out.push_back(
        {{"frame", s.frame}, {"points", points}, {"foreground", s.foreground}, {"radius", s.radius}});
  }
  return out;
}

}  // namespace s3o
