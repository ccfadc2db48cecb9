// s3o_native: the native library for Python (the Blender add-on, tests, users' scripts).
//
// Numpy arrays in and out; the GIL is released during native work; the progress callback
// (phase, fraction, message) is called with the GIL held, from whichever thread reports;
// a CancelToken can be set from any Python thread. Errors become s3o_native.InputError
// (bad input), s3o_native.Cancelled, or s3o_native.Error (their base).
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <optional>
#include <set>
#include <string>

#include "s3o/bundle/bundle.h"
#include "s3o/core/error.h"
#include "s3o/core/progress.h"
#include "s3o/core/threads.h"
#include "s3o/pipeline/masks_cache.h"
#include "s3o/pipeline/phases.h"
#include "s3o/pipeline/preprocess.h"
#include "s3o/pipeline/report.h"
#include "s3o/segmentation/segmentation.h"
#include "s3o/segmentation/strokes.h"

namespace py = pybind11;
using nlohmann::json;

namespace {

// json <-> Python through the json module keeps every type exact and the code short.
py::object to_python(const json& j) { return py::module_::import("json").attr("loads")(j.dump()); }
json from_python(const py::handle& o) {
  return json::parse(py::module_::import("json").attr("dumps")(o).cast<std::string>());
}

// Runs native work with the GIL released, reporting progress through a Python callable.
// A Python exception raised in the callback cancels the work and is re-raised here.
class PythonProgress {
 public:
  PythonProgress(py::object callback, std::shared_ptr<s3o::CancelToken> token)
      : callback_(std::move(callback)),
        token_(token ? std::move(token) : std::make_shared<s3o::CancelToken>()),
        state_(std::make_shared<State>()) {}

  s3o::Progress progress() const {
    if (callback_.is_none()) return s3o::Progress(nullptr, token_);
    auto state = state_;
    auto token = token_;
    py::object callback = callback_;
    return s3o::Progress(
        [state, token, callback](const std::string& phase, double f, const std::string& m) {
          py::gil_scoped_acquire gil;
          if (state->error) return;
          try {
            callback(phase, f, m);
          } catch (py::error_already_set& e) {
            state->error = std::make_unique<py::error_already_set>(std::move(e));
            token->cancel();
          }
        },
        token_);
  }

  template <typename F>
  auto run(F&& work) {
    try {
      py::gil_scoped_release release;
      return work(progress());
    } catch (const s3o::Cancelled&) {
      if (state_->error) {
        py::error_already_set e = std::move(*state_->error);
        state_->error.reset();
        throw e;
      }
      throw;
    }
  }

 private:
  struct State {
    std::unique_ptr<py::error_already_set> error;
    ~State() {
      if (error) {
        py::gil_scoped_acquire gil;
        error.reset();
      }
    }
  };
  py::object callback_;
  std::shared_ptr<s3o::CancelToken> token_;
  std::shared_ptr<State> state_;
};

template <typename T>
py::array_t<T> stack(const std::vector<cv::Mat>& mats) {
  if (mats.empty()) return py::array_t<T>(std::vector<py::ssize_t>{0});
  const cv::Mat& m0 = mats[0];
  std::vector<py::ssize_t> shape = {static_cast<py::ssize_t>(mats.size()), m0.rows, m0.cols};
  if (m0.channels() > 1) shape.push_back(m0.channels());
  py::array_t<T> a(shape);
  const size_t per = m0.total() * m0.elemSize();
  for (size_t i = 0; i < mats.size(); ++i) {
    cv::Mat c = mats[i].isContinuous() ? mats[i] : mats[i].clone();
    std::memcpy(reinterpret_cast<char*>(a.mutable_data()) + per * i, c.data, per);
  }
  return a;
}

template <typename Matrix>
py::array_t<typename Matrix::Scalar> to_array(const Matrix& m) {
  py::array_t<typename Matrix::Scalar> a({m.rows(), m.cols()});
  std::memcpy(a.mutable_data(), m.data(), sizeof(typename Matrix::Scalar) * m.size());
  return a;
}

template <typename Matrix>
Matrix from_array(const py::handle& h, int cols, const std::string& name) {
  using S = typename Matrix::Scalar;
  auto a = py::array_t<S, py::array::c_style | py::array::forcecast>::ensure(h);
  if (!a || a.ndim() != 2 || (cols > 0 && a.shape(1) != cols))
    throw s3o::InputError(name + " must be a 2-D array" +
                          (cols > 0 ? " with " + std::to_string(cols) + " columns" : ""));
  Matrix m(a.shape(0), a.shape(1));
  std::memcpy(m.data(), a.data(), sizeof(S) * m.size());
  return m;
}

py::dict bundle_to_python(const s3o::Bundle& b) {
  py::dict d;
  const int T = b.num_frames(), B = b.num_bones(), N = b.num_vertices();
  d["canonical_vertices"] = to_array(b.canonical_vertices);
  d["faces"] = to_array(b.faces);
  d["skin_weights"] = to_array(b.skin_weights);
  py::array_t<float> G({T, B, 4, 4});
  auto g = G.mutable_unchecked<4>();
  for (int t = 0; t < T; ++t)
    for (int k = 0; k < B; ++k)
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) g(t, k, r, c) = b.bone_transforms[t][k](r, c);
  d["bone_transforms"] = G;
  py::array_t<float> P({T, N, 3});
  for (int t = 0; t < T; ++t)
    std::memcpy(P.mutable_data(t), b.posed_vertices[t].data(), sizeof(float) * N * 3);
  d["posed_vertices"] = P;
  py::array_t<float> K({T, 3, 3});
  auto k = K.mutable_unchecked<3>();
  for (int t = 0; t < T; ++t)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) k(t, r, c) = b.intrinsics[t](r, c);
  d["intrinsics"] = K;
  json meta = b.extra.is_object() ? b.extra : json::object();
  meta["format"] = "s3o-bundle";
  meta["version"] = 1;
  meta["image_size"] = {b.image_width, b.image_height};
  meta["fps"] = b.fps ? json(*b.fps) : json(nullptr);
  meta["frames"] = b.frames;
  json bones = json::array();
  for (const auto& bone : b.bones)
    bones.push_back({{"name", bone.name}, {"parent", bone.parent},
                     {"head", {bone.head.x(), bone.head.y(), bone.head.z()}},
                     {"tail", {bone.tail.x(), bone.tail.y(), bone.tail.z()}}});
  meta["bones"] = bones;
  meta["phases"] = b.phases;
  meta["settings"] = b.settings;
  d["meta"] = to_python(meta);
  return d;
}

s3o::Bundle bundle_from_python(const py::dict& d) {
  auto need = [&d](const char* key) -> py::handle {
    if (!d.contains(key)) throw s3o::InputError(std::string("the bundle needs '") + key + "'");
    return d[key];
  };
  s3o::Bundle b;
  const json meta = from_python(need("meta"));
  try {
    b.image_width = meta.at("image_size").at(0);
    b.image_height = meta.at("image_size").at(1);
    if (meta.contains("fps") && !meta["fps"].is_null()) b.fps = meta["fps"].get<double>();
    b.frames = meta.at("frames").get<std::vector<std::string>>();
    for (const auto& jb : meta.at("bones")) {
      s3o::BundleBone bone;
      bone.name = jb.at("name");
      bone.parent = jb.at("parent");
      for (int i = 0; i < 3; ++i) {
        bone.head[i] = jb.at("head").at(i);
        bone.tail[i] = jb.at("tail").at(i);
      }
      b.bones.push_back(bone);
    }
    b.phases = meta.value("phases", json::object());
    b.settings = meta.value("settings", json::object());
    static const std::set<std::string> known = {"format", "version", "image_size", "fps",
                                                "frames", "bones", "phases", "settings"};
    for (auto it = meta.begin(); it != meta.end(); ++it)
      if (!known.count(it.key())) b.extra[it.key()] = it.value();
  } catch (const json::exception& e) {
    throw s3o::InputError(std::string("the bundle's meta lacks an entry or has one of the wrong type (") +
                          e.what() + ")");
  }
  b.canonical_vertices = from_array<s3o::RowMatrixXf>(need("canonical_vertices"), 3, "canonical_vertices");
  b.faces = from_array<s3o::RowMatrixXi>(need("faces"), 3, "faces");
  b.skin_weights = from_array<s3o::RowMatrixXf>(need("skin_weights"), 0, "skin_weights");
  auto G = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(need("bone_transforms"));
  auto P = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(need("posed_vertices"));
  auto K = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(need("intrinsics"));
  if (!G || G.ndim() != 4 || G.shape(2) != 4 || G.shape(3) != 4)
    throw s3o::InputError("bone_transforms must be a (T, B, 4, 4) array");
  if (!P || P.ndim() != 3 || P.shape(2) != 3) throw s3o::InputError("posed_vertices must be (T, N, 3)");
  if (!K || K.ndim() != 3 || K.shape(1) != 3 || K.shape(2) != 3)
    throw s3o::InputError("intrinsics must be (T, 3, 3)");
  auto g = G.unchecked<4>();
  b.bone_transforms.assign(G.shape(0), std::vector<Eigen::Matrix4f>(G.shape(1)));
  for (py::ssize_t t = 0; t < G.shape(0); ++t)
    for (py::ssize_t k = 0; k < G.shape(1); ++k)
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) b.bone_transforms[t][k](r, c) = g(t, k, r, c);
  for (py::ssize_t t = 0; t < P.shape(0); ++t) {
    s3o::RowMatrixXf m(P.shape(1), 3);
    std::memcpy(m.data(), P.data(t), sizeof(float) * m.size());
    b.posed_vertices.push_back(std::move(m));
  }
  auto k = K.unchecked<3>();
  for (py::ssize_t t = 0; t < K.shape(0); ++t) {
    Eigen::Matrix3f m;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m(r, c) = k(t, r, c);
    b.intrinsics.push_back(m);
  }
  return b;
}

s3o::PreprocessOptions preprocess_options(const std::string& footage, const std::string& masks,
                                          const std::optional<std::string>& cache, int working_size,
                                          int subject_size, std::optional<double> fps,
                                          const std::string& flow, const std::string& dis_preset,
                                          int threads) {
  s3o::PreprocessOptions o;
  o.footage.footage = footage;
  o.footage.masks = masks;
  o.footage.working_size = working_size;
  o.footage.subject_size = subject_size;
  o.footage.fps = fps;
  o.flow.method = flow;
  o.flow.dis_preset = dis_preset;
  o.cache_dir = cache.value_or("");
  o.threads = threads;
  return o;
}

// The keyword arguments every phase takes, after footage, masks and out.
s3o::PhaseOptions phase_options(const std::string& footage, const std::string& masks,
                                const std::string& out, const py::kwargs& kw) {
  auto get = [&kw](const char* key, auto fallback) {
    using T = decltype(fallback);
    return kw.contains(key) && !kw[key].is_none() ? kw[key].cast<T>() : fallback;
  };
  static const std::set<std::string> known = {
      "cache", "working_size", "subject_size", "fps", "flow", "dis_preset", "threads", "canonical_frame",
      "mesh_vertices", "symmetry", "fresh", "debug_pictures", "merge_threshold", "epochs",
      "learn_skeleton", "rest_prior", "texture", "limb_plane", "midline_plane", "laplacian", "box", "box_frame",
      "strokes", "masks_from_box", "near_by_image", "lift_hypotheses"};
  for (const auto& item : kw) {
    const std::string key = py::str(item.first);
    if (!known.count(key)) throw s3o::InputError("unknown setting '" + key + "'");
  }
  s3o::PhaseOptions o;
  std::optional<double> fps;
  if (kw.contains("fps") && !kw["fps"].is_none()) fps = kw["fps"].cast<double>();
  o.preprocess = preprocess_options(footage, masks,
                                    get("cache", std::string()).empty()
                                        ? std::optional<std::string>()
                                        : std::optional<std::string>(get("cache", std::string())),
                                    get("working_size", s3o::FootageOptions().working_size),
                                    get("subject_size", s3o::FootageOptions().subject_size), fps,
                                    get("flow", std::string("dis")),
                                    get("dis_preset", std::string("medium")), get("threads", 0));
  o.coarse.canonical.frame = get("canonical_frame", -1);
  o.coarse.mesh.target_vertices = get("mesh_vertices", 2000);
  o.coarse.lift.symmetry = get("symmetry", true);
  o.coarse.lift.near_by_image = get("near_by_image", false);
  o.skeleton_update.merge_threshold = get("merge_threshold", o.skeleton_update.merge_threshold);
  o.fine.energy.rest_prior = get("rest_prior", 0.0);
  o.fine.energy.texture = get("texture", o.fine.energy.texture);
  o.fine.energy.limb_plane = get("limb_plane", o.fine.energy.limb_plane);
  o.fine.energy.midline_plane = get("midline_plane", o.fine.energy.midline_plane);
  o.fine.energy.laplacian = get("laplacian", o.fine.energy.laplacian);
  o.learn_skeleton = get("learn_skeleton", true);
  o.lift_hypotheses = get("lift_hypotheses", true);
  if (get("epochs", -1) >= 0) o.fine.epochs = get("epochs", -1);
  o.reuse_cache = !get("fresh", false);
  o.debug_pictures = get("debug_pictures", true);
  o.masks_from_box = get("masks_from_box", false);  // the masks were made by masks()
  o.out = out;
  return o;
}

s3o::FlowOptions flow_options(const std::string& method, const std::string& dis_preset) {
  s3o::FlowOptions f;
  f.method = method;
  f.dis_preset = dis_preset;
  return f;
}

// The strokes= of masks() and the phases: None, or a list of dicts as segmentation/strokes.h
// reads them (frame, points, foreground, radius).
std::vector<s3o::MaskStroke> strokes_from_python(const py::object& strokes) {
  if (strokes.is_none()) return {};
  std::string text;
  try {
    text = py::module_::import("json").attr("dumps")(strokes).cast<std::string>();
  } catch (const py::error_already_set&) {
    throw s3o::InputError("strokes must be a list of dicts with frame, points, foreground and radius");
  }
  return s3o::strokes_from_json(json::parse(text), "strokes");
}

// Binds a phase: f(footage, masks, out, *, progress=None, cancel=None, **settings) -> dict.
// With box=(x0, y0, x1, y1) (and box_frame) and masks None, the masks are made from the box
// and cached first, as the CLI's --box does.
template <typename Phase>
void def_phase(py::module_& m, const char* name, Phase phase, const char* doc) {
  m.def(
      name,
      [phase](const std::string& footage, std::optional<std::string> masks, const std::string& out,
              py::object progress, std::shared_ptr<s3o::CancelToken> cancel, py::kwargs kw) {
        const bool has_box = kw.contains("box") && !kw["box"].is_none();
        if (has_box == masks.has_value())
          throw s3o::InputError(has_box ? "give either masks or a box, not both"
                                        : "give the subject's masks or a box around it on one frame");
        s3o::PhaseOptions options = phase_options(footage, masks.value_or(""), out, kw);
        options.masks_from_box = options.masks_from_box || has_box;
        std::optional<s3o::SegmentationOptions> seg;
        if (has_box) {
          const int box_frame = kw.contains("box_frame") ? kw["box_frame"].cast<int>() : 0;
          seg = s3o::box_segmentation_options(kw["box"].cast<std::vector<double>>(), box_frame,
                                              options.preprocess.footage.working_size,
                                              options.preprocess.flow);
          if (kw.contains("strokes")) seg->strokes = strokes_from_python(kw["strokes"]);
        } else if (kw.contains("strokes") && !kw["strokes"].is_none()) {
          throw s3o::InputError("strokes correct the masks made from a box; give box= with them");
        }
        PythonProgress runner(progress, cancel);
        const s3o::PhaseResult r = runner.run([&](const s3o::Progress& pr) {
          if (seg) {
            s3o::set_thread_count(options.preprocess.threads);
            options.preprocess.footage.masks =
                s3o::ensure_box_masks(footage, options.preprocess.cache_dir, *seg, pr).folder;
          }
          return phase(options, pr);
        });
        return to_python(r.summary);
      },
      py::arg("footage"), py::arg("masks"), py::arg("out"), py::kw_only(),
      py::arg("progress") = py::none(), py::arg("cancel") = nullptr, doc);
}

}  // namespace

PYBIND11_MODULE(s3o_native, m) {
  m.doc() = "S3O native library: footage, flow, phases and bundles";
  m.attr("__version__") = S3O_VERSION;
  m.attr("PYTHON_VERSION") = S3O_PYTHON_VERSION;

  static py::exception<s3o::Error> error(m, "Error");
  static py::exception<s3o::InputError> input_error(m, "InputError", error.ptr());
  static py::exception<s3o::Cancelled> cancelled(m, "Cancelled", error.ptr());
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const s3o::InputError& e) {
      PyErr_SetString(input_error.ptr(), e.what());
    } catch (const s3o::Cancelled& e) {
      PyErr_SetString(cancelled.ptr(), e.what());
    } catch (const s3o::Error& e) {
      PyErr_SetString(error.ptr(), e.what());
    } catch (const nlohmann::json::exception& e) {
      PyErr_SetString(error.ptr(), e.what());
    } catch (const cv::Exception& e) {
      PyErr_SetString(error.ptr(), (std::string("OpenCV failed: ") + e.what()).c_str());
    }
  });

  py::class_<s3o::CancelToken, std::shared_ptr<s3o::CancelToken>>(
      m, "CancelToken", "Set from any thread to stop the native work at its next check.")
      .def(py::init<>())
      .def("cancel", &s3o::CancelToken::cancel)
      .def_property_readonly("cancelled", &s3o::CancelToken::cancelled);

  m.def(
      "preprocess",
      [](const std::string& footage, const std::string& masks, std::optional<std::string> cache,
         int working_size, int subject_size, std::optional<double> fps, const std::string& flow,
         const std::string& dis_preset, int threads, py::object progress,
         std::shared_ptr<s3o::CancelToken> cancel, std::optional<std::string> out, bool arrays) {
        const auto options = preprocess_options(footage, masks, cache, working_size, subject_size,
                                                fps, flow, dis_preset, threads);
        PythonProgress runner(progress, cancel);
        auto p = runner.run([&](const s3o::Progress& pr) {
          auto result = std::make_shared<s3o::Preprocessed>(s3o::preprocess(options, pr));
          if (out) s3o::write_preprocess_report(*out, *result);
          return result;
        });
        py::dict d = to_python(s3o::preprocess_summary(*p));
        if (arrays) {
          d["images"] = stack<uint8_t>(p->footage.frames);
          d["masks"] = stack<uint8_t>(p->footage.masks);
          d["flow_forward"] = stack<float>(p->flow.forward);
          d["flow_backward"] = stack<float>(p->flow.backward);
          d["valid_forward"] = stack<uint8_t>(p->flow.forward_valid);
          d["valid_backward"] = stack<uint8_t>(p->flow.backward_valid);
        }
        return d;
      },
      py::arg("footage"), py::arg("masks"), py::arg("cache") = py::none(),
      py::arg("working_size") = s3o::FootageOptions().working_size,
      py::arg("subject_size") = s3o::FootageOptions().subject_size,
      py::arg("fps") = py::none(), py::arg("flow") = "dis",
      py::arg("dis_preset") = "medium", py::arg("threads") = 0, py::arg("progress") = py::none(),
      py::arg("cancel") = nullptr, py::arg("out") = py::none(), py::arg("arrays") = false,
      "Read footage and masks, compute forward/backward optical flow, cache them.\n"
      "working_size is the long side of the working resolution (0 = original); where the\n"
      "subject is smaller than subject_size pixels across in more than one frame of ten, the\n"
      "resolution rises toward the original (0 = never).\n"
      "Returns a summary dict; with arrays=True also images (T,H,W,3 BGR uint8), masks\n"
      "(T,H,W uint8), flow_forward/flow_backward (T-1,H,W,2 float32) and valid_* (T-1,H,W).");

  def_phase(m, "coarse", &s3o::run_coarse,
            "The coarse phase into the bundle folder `out`. Settings as keywords: cache,\n"
            "working_size, subject_size, fps, flow, dis_preset, threads, canonical_frame (-1 = auto),\n"
            "mesh_vertices, symmetry, near_by_image (lift the lower, longer leg of each mirrored\n"
            "pair toward the camera; off by default), fresh, debug_pictures, masks_from_box (the masks were\n"
            "made by masks(): every fit then uses the silhouette loss meant for made masks;\n"
            "box= sets it; with box=, box_frame= and strokes= as masks() takes them).\n"
            "Returns a summary dict with 'bundle', 'canonical_frame', 'canonical_iou',\n"
            "'bones', 'phases', ...");

  def_phase(m, "fine", &s3o::run_fine,
            "The motion and fine-shape phase with skeleton learning (running the coarse\n"
            "phase first unless cached). Settings as coarse() plus merge_threshold (t_o),\n"
            "epochs, learn_skeleton, rest_prior (0 = off), texture (the vertex colours'\n"
            "weight in the joint solve; 0 = off), limb_plane (the mirrored limbs' bending out\n"
            "of the body's plane of symmetry, pixels per radian; 0 = off), midline_plane (the\n"
            "same for the bones without a mirror; 0 = off), laplacian (the Laplacian of the\n"
            "shape's displacement, pixels per canonical unit, 8 by default; lower lets the fit\n"
            "fold the surface), lift_hypotheses (True: where the image cues put the other leg of a\n"
            "mirrored pair near the camera, fit from both lifts and keep the one that agrees\n"
            "better with the footage; the summary's 'lifts' lists both).");
  def_phase(m, "reconstruct", &s3o::run_reconstruct,
            "All phases, footage to bundle; the same settings as fine().");

  m.def(
      "masks",
      [](const std::string& footage, const std::string& out, const std::vector<double>& box,
         int box_frame, int working_size, const std::string& flow, const std::string& dis_preset,
         int threads, py::object strokes, py::object progress, std::shared_ptr<s3o::CancelToken> cancel) {
        s3o::SegmentationOptions o = s3o::box_segmentation_options(
            box, box_frame, working_size, flow_options(flow, dis_preset));
        o.strokes = strokes_from_python(strokes);
        s3o::require(threads >= 0 && threads <= 256,
                     "the thread count must be between 0 (all cores) and 256");
        PythonProgress runner(progress, cancel);
        const json summary = runner.run([&](const s3o::Progress& pr) {
          s3o::set_thread_count(threads);
          return s3o::write_box_masks(footage, out, o, pr);
        });
        return to_python(summary);
      },
      py::arg("footage"), py::arg("out"), py::kw_only(), py::arg("box"), py::arg("box_frame") = 0,
      py::arg("working_size") = 480, py::arg("flow") = "dis", py::arg("dis_preset") = "medium",
      py::arg("threads") = 0, py::arg("strokes") = py::none(), py::arg("progress") = py::none(),
      py::arg("cancel") = nullptr,
      "Make a mask for every frame of the footage from a box (x0, y0, x1, y1, pixels of the\n"
      "original frames) around the subject on frame box_frame (0-based), and write them as a\n"
      "mask folder at out (%05d.png, 0/255). strokes: corrections, a list of dicts\n"
      "{'frame': N, 'points': [[x, y], ...], 'foreground': True, 'radius': 5} (original\n"
      "pixels; foreground False marks background), obeyed on their frames and carried on.\n"
      "Returns a dict: masks, frames, original_size, working_size, box, box_frame,\n"
      "area_fraction (per frame), seconds.");
  m.def(
      "read_bundle",
      [](const std::string& path) {
        s3o::Bundle b;
        {
          py::gil_scoped_release release;
          b = s3o::read_bundle(path);
        }
        return bundle_to_python(b);
      },
      py::arg("path"), "Read a bundle into a dict of numpy arrays plus 'meta'.");
  m.def(
      "write_bundle",
      [](const std::string& path, const py::dict& d) {
        s3o::Bundle b = bundle_from_python(d);
        py::gil_scoped_release release;
        s3o::write_bundle(path, b);
      },
      py::arg("path"), py::arg("bundle"),
      "Validate and write a bundle (dict as read_bundle returns) atomically.");
}
