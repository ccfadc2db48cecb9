#include "s3o/render/ray_scene.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <opencv2/core/utility.hpp>

#include "s3o/core/error.h"

namespace s3o {

namespace {

void throw_if_embree_failed(RTCDevice device, const char* what);

}  // namespace

RayDevice::RayDevice() {
  RTCDevice device = rtcNewDevice(nullptr);
  if (!device) {
    throw_if_embree_failed(nullptr, "start");
    throw Error("the ray caster (Embree) failed to start");
  }
  device_ = device;
}

RayDevice::~RayDevice() {
  if (device_) rtcReleaseDevice(static_cast<RTCDevice>(device_));
}

struct RayScene::Impl {
  std::shared_ptr<const RayDevice> device;  // outlives the scene
  RTCScene scene = nullptr;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
  }
};

namespace {

void throw_if_embree_failed(RTCDevice device, const char* what) {
  const RTCError e = rtcGetDeviceError(device);
  if (e != RTC_ERROR_NONE)
    throw Error(std::string("the ray caster (Embree) failed to ") + what + " (error " +
                std::to_string(static_cast<int>(e)) + ")");
}

void fill_ray(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double tnear, double tfar,
              RTCRay* ray) {
  ray->org_x = static_cast<float>(o.x());
  ray->org_y = static_cast<float>(o.y());
  ray->org_z = static_cast<float>(o.z());
  ray->dir_x = static_cast<float>(d.x());
  ray->dir_y = static_cast<float>(d.y());
  ray->dir_z = static_cast<float>(d.z());
  ray->tnear = static_cast<float>(tnear);
  ray->tfar = static_cast<float>(tfar);
  ray->time = 0;
  ray->mask = 0xFFFFFFFFu;
  ray->id = 0;
  ray->flags = 0;
}

}  // namespace

RayScene::RayScene(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                   std::shared_ptr<const RayDevice> device)
    : impl_(std::make_unique<Impl>()), V_(V), F_(F) {
  const int N = static_cast<int>(V.rows());
  const int M = static_cast<int>(F.rows());
  if (N > 0 && V.cols() != 3) throw InputError("vertices must be an N x 3 matrix");
  if (M > 0 && F.cols() != 3) throw InputError("faces must be an M x 3 matrix of vertex indices");
  if (!V.allFinite()) throw InputError("the posed mesh has non-finite vertices");
  if (M > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= N))
    throw InputError("a face refers to a vertex that does not exist");
  if (N >= 2) extent_ = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();

  impl_->device = device ? std::move(device) : std::make_shared<const RayDevice>();
  const RTCDevice dev = static_cast<RTCDevice>(impl_->device->handle());
  impl_->scene = rtcNewScene(dev);
  // Robust traversal: rays through shared edges and vertices never slip between faces.
  rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);
  // A quick build: a scene serves one frame's few thousand rays, and the low-quality BVH
  // builds in half the time for a negligible cost in traversal.
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_LOW);
  if (M > 0) {
    RTCGeometry geom = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(geom, RTC_BUILD_QUALITY_LOW);
    auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), N));
    auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), M));
    if (!vb || !ib) {
      rtcReleaseGeometry(geom);
      throw_if_embree_failed(dev, "allocate the mesh");
      throw Error("the ray caster (Embree) could not allocate the mesh");
    }
    for (int n = 0; n < N; ++n)
      for (int k = 0; k < 3; ++k) vb[3 * n + k] = static_cast<float>(V(n, k));
    for (int f = 0; f < M; ++f)
      for (int k = 0; k < 3; ++k) ib[3 * f + k] = static_cast<unsigned>(F(f, k));
    rtcCommitGeometry(geom);
    rtcAttachGeometry(impl_->scene, geom);
    rtcReleaseGeometry(geom);  // the scene holds it now
  }
  rtcCommitScene(impl_->scene);
  throw_if_embree_failed(dev, "build its scene");
}

RayScene::~RayScene() = default;
RayScene::RayScene(RayScene&&) noexcept = default;
RayScene& RayScene::operator=(RayScene&&) noexcept = default;

RayScene::Hit RayScene::intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                  double tnear, double tfar) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  fill_ray(origin, direction, tnear, tfar, &rh.ray);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rh);
  Hit hit;
  if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
    hit.face = static_cast<int>(rh.hit.primID);
    hit.t = rh.ray.tfar;
    hit.barycentric << 1.0 - rh.hit.u - rh.hit.v, rh.hit.u, rh.hit.v;
  }
  return hit;
}

bool RayScene::occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                        double tnear, double tfar) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  fill_ray(origin, direction, tnear, tfar, &ray);
  rtcOccluded1(impl_->scene, &context, &ray);
  // Embree marks an occluded ray by setting tfar to -inf.
  return ray.tfar < 0;
}

void VisibilityOptions::Check() const {
  require(tolerance >= 0 && tolerance < 1, "visibility tolerance must be in [0, 1)");
  require(near >= 0 && std::isfinite(near), "visibility near must be non-negative");
}

std::vector<uint8_t> vertex_visibility(const RayScene& scene, const PinholeCamera& camera,
                                       const VisibilityOptions& options) {
  options.Check();
  camera.Check();
  const Eigen::MatrixXd& V = scene.vertices();
  const int N = static_cast<int>(V.rows());
  std::vector<uint8_t> visible(N, 0);
  const double slack = options.tolerance * scene.extent();
  cv::parallel_for_(cv::Range(0, N), [&](const cv::Range& range) {
    for (int n = range.start; n < range.end; ++n) {
      const Eigen::Vector3d x = V.row(n).transpose();
      Eigen::Vector2d uv;
      if (!project(camera, x, &uv, options.near)) continue;
      if (options.inside_image_only &&
          (uv.x() < 0 || uv.y() < 0 || uv.x() >= camera.width || uv.y() >= camera.height))
        continue;
      // Ray from the camera centre with t = 1 at the vertex; anything hit before
      // 1 - slack / |x| hides it.
      const double dist = x.norm();
      const double tfar = 1.0 - slack / dist;  // dist > near > 0
      if (tfar <= 0) continue;  // the vertex sits within the slack of the camera
      visible[n] = scene.occluded(Eigen::Vector3d::Zero(), x, 0.0, tfar) ? 0 : 1;
    }
  });
  return visible;
}

std::vector<uint8_t> vertex_visibility(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                       const PinholeCamera& camera,
                                       const VisibilityOptions& options) {
  const RayScene scene(V, F);
  return vertex_visibility(scene, camera, options);
}

DepthRender render_depth(const RayScene& scene, const PinholeCamera& camera) {
  camera.Check();
  const int W = camera.width, H = camera.height;
  DepthRender out;
  out.depth = cv::Mat::zeros(H, W, CV_32FC1);
  out.face = cv::Mat(H, W, CV_32SC1, cv::Scalar(-1));
  out.barycentric = cv::Mat::zeros(H, W, CV_32FC3);
  if (scene.faces().rows() == 0) return out;

  // Only pixels inside the projected bounding box can be hit, unless part of the mesh is
  // behind the camera (then its projection is unbounded).
  int x0 = 0, x1 = W, y0 = 0, y1 = H;
  std::vector<uint8_t> in_front;
  const Eigen::MatrixXd uv = project_vertices(camera, scene.vertices(), &in_front);
  if (std::all_of(in_front.begin(), in_front.end(), [](uint8_t f) { return f != 0; })) {
    const Eigen::Vector2d lo = uv.colwise().minCoeff(), hi = uv.colwise().maxCoeff();
    x0 = std::clamp(static_cast<int>(std::floor(lo.x())) - 1, 0, W);
    x1 = std::clamp(static_cast<int>(std::ceil(hi.x())) + 1, 0, W);
    y0 = std::clamp(static_cast<int>(std::floor(lo.y())) - 1, 0, H);
    y1 = std::clamp(static_cast<int>(std::ceil(hi.y())) + 1, 0, H);
  }
  if (x0 >= x1 || y0 >= y1) return out;
  cv::parallel_for_(cv::Range(y0, y1), [&](const cv::Range& rows) {
    for (int j = rows.start; j < rows.end; ++j) {
      float* depth = out.depth.ptr<float>(j);
      int* face = out.face.ptr<int>(j);
      cv::Vec3f* bary = out.barycentric.ptr<cv::Vec3f>(j);
      for (int i = x0; i < x1; ++i) {
        // Direction with Z = 1, so the ray parameter is the depth Z itself.
        const Eigen::Vector3d d((i + 0.5 - camera.cx) / camera.fx,
                                (j + 0.5 - camera.cy) / camera.fy, 1.0);
        const RayScene::Hit hit = scene.intersect(Eigen::Vector3d::Zero(), d, 0.0,
                                                  std::numeric_limits<float>::infinity());
        if (hit.face < 0) continue;
        depth[i] = static_cast<float>(hit.t);
        face[i] = hit.face;
        bary[i] = cv::Vec3f(static_cast<float>(hit.barycentric[0]),
                            static_cast<float>(hit.barycentric[1]),
                            static_cast<float>(hit.barycentric[2]));
      }
    }
  });
  return out;
}

}  // namespace s3o
