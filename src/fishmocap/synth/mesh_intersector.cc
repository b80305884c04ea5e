#include "fishmocap/synth/mesh_intersector.h"

#include <cmath>
#include <limits>
#include <string>

#include <embree3/rtcore.h>

#include "fishmocap/util/check.h"

namespace fishmocap {

struct MeshIntersector::State {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  // Embree works in single precision; coordinates are taken relative to this
  // origin to keep them small.
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
};

namespace {

void ThrowOnError(RTCDevice device, const char* what) {
  const RTCError error = rtcGetDeviceError(device);
  if (error != RTC_ERROR_NONE) FISHMOCAP_THROW("ray tracing (Embree) failed in " << what << ": error " << int(error));
}

}  // namespace

MeshIntersector::MeshIntersector() : state_(std::make_unique<State>()) {
  state_->device = rtcNewDevice("threads=1");
  if (state_->device == nullptr) FISHMOCAP_THROW("ray tracing (Embree): cannot create a device");
}

MeshIntersector::~MeshIntersector() {
  if (state_->scene) rtcReleaseScene(state_->scene);
  rtcReleaseDevice(state_->device);
}

void MeshIntersector::SetMeshes(const std::vector<TriangleMesh>& meshes) {
  if (state_->scene) rtcReleaseScene(state_->scene);
  state_->scene = rtcNewScene(state_->device);
  rtcSetSceneBuildQuality(state_->scene, RTC_BUILD_QUALITY_MEDIUM);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  size_t count = 0;
  for (const TriangleMesh& mesh : meshes) {
    for (const Eigen::Vector3d& vertex : mesh.vertices) sum += vertex;
    count += mesh.vertices.size();
  }
  state_->origin = count ? Eigen::Vector3d(sum / count) : Eigen::Vector3d::Zero();
  bounds_.clear();
  for (const TriangleMesh& mesh : meshes) {
    Eigen::AlignedBox3d box;
    for (const Eigen::Vector3d& vertex : mesh.vertices) box.extend(vertex);
    bounds_.push_back(box);
  }
  for (size_t index = 0; index < meshes.size(); ++index) {
    const TriangleMesh& mesh = meshes[index];
    RTCGeometry geometry = rtcNewGeometry(state_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                                 3 * sizeof(float), mesh.vertices.size()));
    for (size_t v = 0; v < mesh.vertices.size(); ++v) {
      const Eigen::Vector3d local = mesh.vertices[v] - state_->origin;
      for (int k = 0; k < 3; ++k) vertices[3 * v + k] = static_cast<float>(local(k));
    }
    auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                   3 * sizeof(unsigned), mesh.triangles.size()));
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
      for (int k = 0; k < 3; ++k) {
        const int vertex = mesh.triangles[t](k);
        FISHMOCAP_CHECK(vertex >= 0 && vertex < static_cast<int>(mesh.vertices.size()))
            << "mesh " << index << " triangle " << t << " uses vertex " << vertex;
        indices[3 * t + k] = static_cast<unsigned>(vertex);
      }
    }
    rtcCommitGeometry(geometry);
    rtcAttachGeometryByID(state_->scene, geometry, static_cast<unsigned>(index));
    rtcReleaseGeometry(geometry);
  }
  rtcCommitScene(state_->scene);
  ThrowOnError(state_->device, "building the fish meshes");
}

bool MeshIntersector::Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double max_distance,
                                MeshHit* hit) const {
  if (state_->scene == nullptr) return false;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit query;
  const Eigen::Vector3d local = origin - state_->origin;
  query.ray.org_x = static_cast<float>(local.x());
  query.ray.org_y = static_cast<float>(local.y());
  query.ray.org_z = static_cast<float>(local.z());
  query.ray.dir_x = static_cast<float>(direction.x());
  query.ray.dir_y = static_cast<float>(direction.y());
  query.ray.dir_z = static_cast<float>(direction.z());
  query.ray.tnear = 0.0f;
  query.ray.tfar = std::isfinite(max_distance) ? static_cast<float>(max_distance) : std::numeric_limits<float>::infinity();
  query.ray.time = 0.0f;
  query.ray.mask = 0xFFFFFFFFu;
  query.ray.id = 0;
  query.ray.flags = 0;
  query.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  query.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(state_->scene, &context, &query);
  if (query.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  hit->distance = query.ray.tfar;
  hit->mesh = static_cast<int>(query.hit.geomID);
  hit->triangle = static_cast<int>(query.hit.primID);
  hit->normal = Eigen::Vector3d(query.hit.Ng_x, query.hit.Ng_y, query.hit.Ng_z).normalized();
  return true;
}

}  // namespace fishmocap
