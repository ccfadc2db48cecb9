#include "s3o/bundle/bundle.h"

#include <cmath>
#include <set>
#include <sstream>

#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/core/npy.h"

using nlohmann::json;

namespace s3o {

namespace {

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(3);
  s << v;
  return s.str();
}

template <typename Matrix>
void write_matrix(const std::string& path, const Matrix& m) {
  write_npy<typename Matrix::Scalar>(path, m.data(), {static_cast<int64_t>(m.rows()),
                                                      static_cast<int64_t>(m.cols())});
}

RowMatrixXf read_matrix_f(const std::string& path, int cols) {
  NpyArray a = read_npy(path, "<f4", 2);
  if (cols > 0 && a.shape[1] != cols)
    throw InputError(path + " must have " + std::to_string(cols) + " columns, it has " +
                     std::to_string(a.shape[1]));
  RowMatrixXf m(a.shape[0], a.shape[1]);
  std::memcpy(m.data(), a.data.data(), a.data.size());
  return m;
}

json vec3(const Eigen::Vector3f& v) { return json::array({v.x(), v.y(), v.z()}); }

Eigen::Vector3f to_vec3(const json& j, const std::string& what) {
  if (!j.is_array() || j.size() != 3) throw InputError(what + " must be a list of 3 numbers");
  return Eigen::Vector3f(j[0].get<float>(), j[1].get<float>(), j[2].get<float>());
}

}  // namespace

std::vector<RowMatrixXf> linear_blend_skinning(
    const RowMatrixXf& X, const RowMatrixXf& W,
    const std::vector<std::vector<Eigen::Matrix4f>>& G) {
  std::vector<RowMatrixXf> posed(G.size());
  for (size_t t = 0; t < G.size(); ++t) {
    RowMatrixXf P = RowMatrixXf::Zero(X.rows(), 3);
    for (int b = 0; b < W.cols(); ++b) {
      const Eigen::Matrix4d g = G[t][b].cast<double>();
      for (int n = 0; n < X.rows(); ++n) {
        const double w = W(n, b);
        if (w == 0) continue;
        const Eigen::Vector3d x = X.row(n).transpose().cast<double>();
        const Eigen::Vector3d y = g.topLeftCorner<3, 3>() * x + g.topRightCorner<3, 1>();
        P.row(n) += (w * y).cast<float>().transpose();
      }
    }
    posed[t] = std::move(P);
  }
  return posed;
}

void validate_bundle(const Bundle& b) {
  const int T = b.num_frames(), B = b.num_bones(), N = b.num_vertices();
  auto fail = [](const std::string& m) { throw Error("the bundle is not valid: " + m); };
  if (b.image_width <= 0 || b.image_height <= 0) fail("the image size must be positive");
  if (T == 0) fail("it has no frames");
  if (B == 0) fail("it has no bones");
  if (N == 0 || b.canonical_vertices.cols() != 3) fail("canonical vertices must be N x 3, N > 0");
  if (b.faces.cols() != 3 || b.faces.rows() == 0) fail("faces must be F x 3, F > 0");
  if (b.faces.minCoeff() < 0 || b.faces.maxCoeff() >= N) fail("a face index is out of range");
  if (b.skin_weights.rows() != N || b.skin_weights.cols() != B)
    fail("skin weights must be N x B (" + std::to_string(N) + " x " + std::to_string(B) + ")");
  if (static_cast<int>(b.bone_transforms.size()) != T) fail("bone transforms need one entry per frame");
  for (const auto& g : b.bone_transforms)
    if (static_cast<int>(g.size()) != B) fail("bone transforms need one matrix per bone");
  if (static_cast<int>(b.posed_vertices.size()) != T) fail("posed vertices need one entry per frame");
  for (const auto& p : b.posed_vertices)
    if (p.rows() != N || p.cols() != 3) fail("posed vertices must be N x 3 per frame");
  if (static_cast<int>(b.intrinsics.size()) != T) fail("intrinsics need one matrix per frame");
  if (!b.canonical_vertices.allFinite() || !b.skin_weights.allFinite())
    fail("canonical vertices or skin weights hold non-finite values");
  for (int t = 0; t < T; ++t) {
    if (!b.posed_vertices[t].allFinite()) fail("posed vertices of frame " + std::to_string(t) + " are not finite");
    if (!b.intrinsics[t].allFinite() || b.intrinsics[t](0, 0) <= 0 || b.intrinsics[t](1, 1) <= 0)
      fail("intrinsics of frame " + std::to_string(t) + " need positive finite focal lengths");
    for (int k = 0; k < B; ++k)
      if (!b.bone_transforms[t][k].allFinite()) fail("a bone transform is not finite");
  }
  if ((b.skin_weights.array() < -1e-6f).any()) fail("skin weights must not be negative");
  const float row_error = (b.skin_weights.rowwise().sum().array() - 1.0f).abs().maxCoeff();
  if (row_error > 1e-3f) fail("skin weight rows must sum to 1 (off by " + fmt(row_error) + ")");
  std::set<std::string> names;
  for (int i = 0; i < B; ++i) {
    const BundleBone& bone = b.bones[i];
    if (i == 0 && bone.parent != -1) fail("the first bone must be the root (parent -1)");
    if (i > 0 && (bone.parent < 0 || bone.parent >= i))
      fail("bone " + std::to_string(i) + " (" + bone.name + ") must have a parent before it");
    if (!names.insert(bone.name).second) fail("bone name '" + bone.name + "' is used twice");
  }
  const float extent =
      std::max(1e-12f, (b.canonical_vertices.colwise().maxCoeff() -
                        b.canonical_vertices.colwise().minCoeff()).maxCoeff());
  const auto lbs = linear_blend_skinning(b.canonical_vertices, b.skin_weights, b.bone_transforms);
  for (int t = 0; t < T; ++t) {
    const float err = (lbs[t] - b.posed_vertices[t]).cwiseAbs().maxCoeff();
    if (err > 1e-4f * extent + 1e-6f)
      fail("posed vertices of frame " + std::to_string(t) + " differ from linear blend skinning by " +
           fmt(err) + " (allowed " + fmt(1e-4 * extent) + ")");
  }
}

void write_bundle(const std::string& dir, const Bundle& b,
                  const std::function<void(const std::string&)>& extra) {
  validate_bundle(b);
  AtomicFolder folder(dir);
  const int T = b.num_frames(), B = b.num_bones(), N = b.num_vertices();
  write_matrix(folder.file("canonical_vertices.npy"), b.canonical_vertices);
  write_matrix(folder.file("faces.npy"), b.faces);
  write_matrix(folder.file("skin_weights.npy"), b.skin_weights);
  {
    std::vector<float> g;
    g.reserve(static_cast<size_t>(T) * B * 16);
    for (const auto& frame : b.bone_transforms)
      for (const auto& m : frame)
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) g.push_back(m(r, c));
    write_npy<float>(folder.file("bone_transforms.npy"), g.data(), {T, B, 4, 4});
  }
  {
    std::vector<float> p;
    p.reserve(static_cast<size_t>(T) * N * 3);
    for (const auto& m : b.posed_vertices) p.insert(p.end(), m.data(), m.data() + m.size());
    write_npy<float>(folder.file("posed_vertices.npy"), p.data(), {T, N, 3});
  }
  {
    std::vector<float> k;
    for (const auto& m : b.intrinsics)
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) k.push_back(m(r, c));
    write_npy<float>(folder.file("intrinsics.npy"), k.data(), {T, 3, 3});
  }
  json meta = b.extra.is_object() ? b.extra : json::object();
  meta["format"] = "s3o-bundle";
  meta["version"] = 1;
  meta["image_size"] = {b.image_width, b.image_height};
  meta["fps"] = b.fps ? json(*b.fps) : json(nullptr);
  meta["frames"] = b.frames;
  json bones = json::array();
  for (const auto& bone : b.bones)
    bones.push_back({{"name", bone.name}, {"parent", bone.parent}, {"head", vec3(bone.head)},
                     {"tail", vec3(bone.tail)}});
  meta["bones"] = bones;
  meta["phases"] = b.phases;
  meta["settings"] = b.settings;
  write_text_atomic(folder.file("reconstruction.json"), meta.dump(1));
  if (extra) extra(folder.path());
  folder.commit();
}

Bundle read_bundle(const std::string& dir) {
  if (!is_directory(dir)) throw InputError("the bundle " + dir + " does not exist or is not a folder");
  const std::string json_path = dir + "/reconstruction.json";
  json meta;
  try {
    meta = json::parse(read_text(json_path));
  } catch (const json::exception& e) {
    throw InputError(json_path + " is not valid JSON (" + std::string(e.what()) + ")");
  }
  Bundle b;
  try {
    if (meta.value("format", "") != "s3o-bundle")
      throw InputError(json_path + " is not an S3O bundle (\"format\" must be \"s3o-bundle\")");
    b.image_width = meta.at("image_size").at(0);
    b.image_height = meta.at("image_size").at(1);
    if (meta.contains("fps") && !meta["fps"].is_null()) b.fps = meta["fps"].get<double>();
    b.frames = meta.at("frames").get<std::vector<std::string>>();
    for (const auto& jb : meta.at("bones")) {
      BundleBone bone;
      bone.name = jb.at("name");
      bone.parent = jb.at("parent");
      bone.head = to_vec3(jb.at("head"), json_path + ": a bone's head");
      bone.tail = to_vec3(jb.at("tail"), json_path + ": a bone's tail");
      b.bones.push_back(bone);
    }
    b.phases = meta.value("phases", json::object());
    b.settings = meta.value("settings", json::object());
    for (auto it = meta.begin(); it != meta.end(); ++it) {
      static const std::set<std::string> known = {"format", "version", "image_size", "fps",
                                                  "frames", "bones", "phases", "settings"};
      if (!known.count(it.key())) b.extra[it.key()] = it.value();
    }
  } catch (const json::exception& e) {
    throw InputError(json_path + " lacks a required entry or has one of the wrong type (" +
                     std::string(e.what()) + ")");
  }
  b.canonical_vertices = read_matrix_f(dir + "/canonical_vertices.npy", 3);
  {
    NpyArray f = read_npy(dir + "/faces.npy", "<i4", 2);
    if (f.shape[1] != 3) throw InputError(dir + "/faces.npy must have 3 columns");
    b.faces.resize(f.shape[0], 3);
    std::memcpy(b.faces.data(), f.data.data(), f.data.size());
  }
  b.skin_weights = read_matrix_f(dir + "/skin_weights.npy", 0);
  const int T = b.num_frames(), N = b.num_vertices();
  {
    NpyArray g = read_npy(dir + "/bone_transforms.npy", "<f4", 4);
    if (g.shape[0] != T || g.shape[2] != 4 || g.shape[3] != 4)
      throw InputError(dir + "/bone_transforms.npy must be (T, B, 4, 4) with T = " + std::to_string(T));
    const float* p = g.as<float>();
    b.bone_transforms.assign(T, std::vector<Eigen::Matrix4f>(g.shape[1]));
    for (int t = 0; t < T; ++t)
      for (int k = 0; k < g.shape[1]; ++k, p += 16)
        b.bone_transforms[t][k] = Eigen::Map<const Eigen::Matrix<float, 4, 4, Eigen::RowMajor>>(p);
  }
  {
    NpyArray pv = read_npy(dir + "/posed_vertices.npy", "<f4", 3);
    if (pv.shape[0] != T || pv.shape[1] != N || pv.shape[2] != 3)
      throw InputError(dir + "/posed_vertices.npy must be (T, N, 3) = (" + std::to_string(T) + ", " +
                       std::to_string(N) + ", 3)");
    for (int t = 0; t < T; ++t) {
      RowMatrixXf m(N, 3);
      std::memcpy(m.data(), pv.as<float>() + static_cast<size_t>(t) * N * 3, sizeof(float) * N * 3);
      b.posed_vertices.push_back(std::move(m));
    }
  }
  {
    NpyArray k = read_npy(dir + "/intrinsics.npy", "<f4", 3);
    if (k.shape[0] != T || k.shape[1] != 3 || k.shape[2] != 3)
      throw InputError(dir + "/intrinsics.npy must be (T, 3, 3) with T = " + std::to_string(T));
    for (int t = 0; t < T; ++t)
      b.intrinsics.push_back(
          Eigen::Map<const Eigen::Matrix<float, 3, 3, Eigen::RowMajor>>(k.as<float>() + 9 * t));
  }
  return b;
}

}  // namespace s3o
