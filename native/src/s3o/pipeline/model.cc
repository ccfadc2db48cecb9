#include "s3o/pipeline/model.h"

#include "s3o/articulation/bundle_export.h"
#include "s3o/core/error.h"
#include "s3o/core/files.h"
#include "s3o/core/npy.h"

using nlohmann::json;

namespace s3o {

namespace {

void write_rows(const std::string& path, const Eigen::MatrixXd& M) {
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> R = M;
  write_npy<double>(path, R.data(), {R.rows(), R.cols()});
}

Eigen::MatrixXd read_rows(const std::string& path, int cols) {
  NpyArray a = read_npy(path, "<f8", 2);
  if (cols >= 0 && a.shape[1] != cols)
    throw InputError(path + " must have " + std::to_string(cols) + " columns");
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      a.as<double>(), a.shape[0], a.shape[1]);
}

json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Vector3d vec(const json& j) { return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()}; }

}  // namespace

void ArticulatedModel::Check() const {
  skeleton.Check();
  const int B = skeleton.size(), N = num_vertices();
  if (N == 0 || vertices.cols() != 3) throw Error("the model has no vertices");
  if (faces.cols() != 3 || faces.rows() == 0) throw Error("the model has no faces");
  if (faces.minCoeff() < 0 || faces.maxCoeff() >= N) throw Error("a face index of the model is out of range");
  if (weights.rows() != N || weights.cols() != B) throw Error("the model's skin weights must be N x B");
  if (gaussians.size() != B) throw Error("the model needs one Gaussian bone per bone");
  gaussians.Check();
  camera.Check();
  for (const auto& p : poses)
    if (p.num_bones() != B) throw Error("a frame pose of the model has the wrong bone count");
  if (canonical_frame < 0 || (!poses.empty() && canonical_frame >= num_frames()))
    throw Error("the model's canonical frame is out of range");
}

Eigen::MatrixXd posed_vertices(const ArticulatedModel& model, int t) {
  return pose_vertices(model.vertices, model.weights, bone_transforms(model.skeleton, model.poses.at(t)));
}

Bundle make_bundle(const ArticulatedModel& model, const Footage& footage, const json& phases,
                   const json& settings) {
  model.Check();
  if (model.num_frames() != footage.num_frames())
    throw Error("the model has " + std::to_string(model.num_frames()) + " frames, the footage " +
                std::to_string(footage.num_frames()));
  Bundle b;
  b.image_width = footage.original_size.width;
  b.image_height = footage.original_size.height;
  b.fps = footage.fps;
  b.frames = footage.frame_names;
  b.bones = bundle_bones(model.skeleton);
  b.canonical_vertices = to_bundle_matrix(model.vertices);
  b.faces = model.faces.cast<int>();
  b.skin_weights = model.weights.cast<float>();
  // float rounding can leave a row a hair off 1; renormalise in float.
  for (int n = 0; n < b.skin_weights.rows(); ++n) b.skin_weights.row(n) /= b.skin_weights.row(n).sum();
  b.bone_transforms = bundle_bone_transforms(model.skeleton, model.poses);
  // Posed vertices from the float arrays, so the bundle's LBS identity holds to rounding.
  b.posed_vertices = linear_blend_skinning(b.canonical_vertices, b.skin_weights, b.bone_transforms);
  const Eigen::Matrix3f K = bundle_intrinsics(model.camera, footage.scale);
  b.intrinsics.assign(model.num_frames(), K);
  b.phases = phases;
  b.settings = settings;
  b.extra["canonical_frame"] = model.canonical_frame;
  return b;
}

void save_model(const std::string& folder, const ArticulatedModel& m) {
  m.Check();
  const int T = m.num_frames(), B = m.skeleton.size();
  json bones = json::array();
  for (const Bone& b : m.skeleton.bones)
    bones.push_back({{"name", b.name}, {"parent", b.parent}, {"head", vec(b.head)},
                     {"tail", vec(b.tail)}, {"radius", b.radius}});
  json meta = {{"format", 1},
               {"bones", bones},
               {"symmetric_bones", m.symmetric_bones},
               {"camera", {{"fx", m.camera.fx}, {"fy", m.camera.fy}, {"cx", m.camera.cx},
                           {"cy", m.camera.cy}, {"width", m.camera.width}, {"height", m.camera.height}}},
               {"canonical_frame", m.canonical_frame},
               {"frames", T}};
  write_rows(folder + "/vertices.npy", m.vertices);
  const Eigen::Matrix<int32_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> F = m.faces.cast<int32_t>();
  write_npy<int32_t>(folder + "/faces.npy", F.data(), {F.rows(), 3});
  write_rows(folder + "/weights.npy", m.weights);
  write_rows(folder + "/gaussian_centers.npy", m.gaussians.centers);
  write_rows(folder + "/gaussian_scales.npy", m.gaussians.scales);
  std::vector<double> orient, trans, rot;
  for (const auto& V : m.gaussians.orientations)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) orient.push_back(V(r, c));
  write_npy<double>(folder + "/gaussian_orientations.npy", orient.data(), {B, 3, 3});
  for (const auto& p : m.poses) {
    trans.insert(trans.end(), p.translation.data(), p.translation.data() + 3);
    rot.insert(rot.end(), p.rotations.data(), p.rotations.data() + 3 * B);
  }
  write_npy<double>(folder + "/pose_translations.npy", trans.data(), {T, 3});
  write_npy<double>(folder + "/pose_rotations.npy", rot.data(), {T, B, 3});
  write_text_atomic(folder + "/model.json", meta.dump(1));
}

ArticulatedModel load_model(const std::string& folder) {
  ArticulatedModel m;
  const std::string path = folder + "/model.json";
  json meta;
  try {
    meta = json::parse(read_text(path));
    if (meta.value("format", 0) != 1) throw InputError(path + " is of an unknown format");
    for (const auto& jb : meta.at("bones")) {
      Bone b;
      b.name = jb.at("name");
      b.parent = jb.at("parent");
      b.head = vec(jb.at("head"));
      b.tail = vec(jb.at("tail"));
      b.radius = jb.at("radius");
      m.skeleton.bones.push_back(b);
    }
    m.symmetric_bones = meta.at("symmetric_bones").get<std::vector<std::array<int, 2>>>();
    const json& c = meta.at("camera");
    m.camera.fx = c.at("fx");
    m.camera.fy = c.at("fy");
    m.camera.cx = c.at("cx");
    m.camera.cy = c.at("cy");
    m.camera.width = c.at("width");
    m.camera.height = c.at("height");
    m.canonical_frame = meta.at("canonical_frame");
  } catch (const json::exception& e) {
    throw InputError(path + " is damaged (" + std::string(e.what()) + ")");
  }
  const int B = m.skeleton.size();
  m.vertices = read_rows(folder + "/vertices.npy", 3);
  NpyArray F = read_npy(folder + "/faces.npy", "<i4", 2);
  m.faces = Eigen::Map<const Eigen::Matrix<int32_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
                F.as<int32_t>(), F.shape[0], F.shape[1]).cast<int>();
  m.weights = read_rows(folder + "/weights.npy", B);
  m.gaussians.centers = read_rows(folder + "/gaussian_centers.npy", 3);
  m.gaussians.scales = read_rows(folder + "/gaussian_scales.npy", 3);
  NpyArray O = read_npy(folder + "/gaussian_orientations.npy", "<f8", 3);
  if (O.shape[0] != B) throw InputError(folder + "/gaussian_orientations.npy has the wrong bone count");
  for (int b = 0; b < B; ++b)
    m.gaussians.orientations.push_back(
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(O.as<double>() + 9 * b));
  NpyArray Tr = read_npy(folder + "/pose_translations.npy", "<f8", 2);
  NpyArray Ro = read_npy(folder + "/pose_rotations.npy", "<f8", 3);
  if (Ro.shape[0] != Tr.shape[0] || Ro.shape[1] != B)
    throw InputError(folder + "/pose_rotations.npy does not match the skeleton");
  for (int64_t t = 0; t < Tr.shape[0]; ++t) {
    FramePose p(B);
    p.translation = Eigen::Map<const Eigen::Vector3d>(Tr.as<double>() + 3 * t);
    p.rotations = Eigen::Map<const RowMatrixX3d>(Ro.as<double>() + 3 * B * t, B, 3);
    m.poses.push_back(p);
  }
  m.Check();
  return m;
}

}  // namespace s3o
