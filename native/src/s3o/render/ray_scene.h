// Embree 3 ray casting on a posed mesh: exact per-vertex visibility (the paper's
// visibility matrix V^t, section 3.3) and a depth / face-id / barycentric render.
//
// Ownership: a RayScene owns its Embree scene and shares its device (a RayDevice, RAII,
// kept alive by every scene made with it; a scene made without one creates its own).
// Building a scene of a few thousand triangles costs a fraction of a millisecond (most of
// it the device when the scene has its own, so pass one RayDevice to the scenes of a
// phase). Both are move-only; their const methods may be called from many threads at once.
// The device is created without a "threads=" setting on purpose: with TBB, Embree turns
// that into a process-wide tbb::global_control, which would throttle OpenCV's pool too.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "s3o/render/camera.h"

namespace s3o {

// An Embree device, to share between the scenes of a phase. Throws Error when Embree
// cannot start.
class RayDevice {
 public:
  RayDevice();
  ~RayDevice();
  RayDevice(const RayDevice&) = delete;
  RayDevice& operator=(const RayDevice&) = delete;
  void* handle() const { return device_; }  // the RTCDevice

 private:
  void* device_ = nullptr;
};

class RayScene {
 public:
  // V: N x 3 vertices in camera space (posed); F: M x 3 vertex indices. Zero-area faces
  // are kept (Embree never reports a hit on them). An empty mesh is allowed (nothing is
  // ever hit). `device`: shared device, or null for one of its own. Throws InputError for
  // indices out of range or non-finite vertices, Error when Embree fails.
  RayScene(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
           std::shared_ptr<const RayDevice> device = nullptr);
  ~RayScene();
  RayScene(RayScene&&) noexcept;
  RayScene& operator=(RayScene&&) noexcept;
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;

  struct Hit {
    int face = -1;         // -1: no hit
    double t = 0;          // ray parameter: origin + t * direction
    Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();  // weights of the face's 3 vertices
  };
  // The first hit in (tnear, tfar) along origin + t * direction (direction need not be unit).
  Hit intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double tnear,
                double tfar) const;
  // Whether anything is hit in (tnear, tfar).
  bool occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double tnear,
                double tfar) const;

  const Eigen::MatrixXd& vertices() const { return V_; }
  const Eigen::MatrixXi& faces() const { return F_; }
  // Diagonal of the vertices' bounding box (0 for fewer than 2 vertices).
  double extent() const { return extent_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Eigen::MatrixXd V_;
  Eigen::MatrixXi F_;
  double extent_ = 0;
};

struct VisibilityOptions {
  // A vertex is hidden when the ray from the camera to it hits the mesh more than
  // tolerance * extent (bounding-box diagonal) before reaching it; the slack keeps
  // a vertex from being hidden by its own faces (float precision, grazing rims).
  double tolerance = 1e-3;
  // Vertices projecting outside the image count as not visible.
  bool inside_image_only = true;
  double near = kDefaultNear;
  void Check() const;  // throws InputError naming the setting
};

// The visibility matrix V^t of the scene's vertices seen from the camera at the origin:
// N entries, 1 = visible. Vertices behind the camera are not visible. Spread over OpenCV's
// threads (each vertex is independent, so the result does not depend on the count).
std::vector<uint8_t> vertex_visibility(const RayScene& scene, const PinholeCamera& camera,
                                       const VisibilityOptions& options = {});
// The same, building the scene of V (N x 3, camera space), F (M x 3) on the way.
std::vector<uint8_t> vertex_visibility(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                       const PinholeCamera& camera,
                                       const VisibilityOptions& options = {});

// One ray through each pixel centre (camera.width x camera.height).
struct DepthRender {
  cv::Mat depth;        // CV_32FC1, camera-space Z of the first surface; 0 where none
  cv::Mat face;         // CV_32SC1, index of that face; -1 where none
  cv::Mat barycentric;  // CV_32FC3, weights of the face's vertices 0, 1, 2; 0 where none
};
DepthRender render_depth(const RayScene& scene, const PinholeCamera& camera);

}  // namespace s3o
