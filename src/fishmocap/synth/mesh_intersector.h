// Ray-triangle queries against the posed fish meshes of one frame (Embree 3,
// wrapped here only).
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace fishmocap {

// A triangle mesh in the world frame (metres).
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
};

struct MeshHit {
  double distance = 0.0;  // metres along the unit ray direction
  int mesh = -1;          // index into the meshes given to SetMeshes
  int triangle = -1;      // index into that mesh's triangles
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit geometric normal; its sign is unspecified
};

class MeshIntersector {
 public:
  MeshIntersector();
  ~MeshIntersector();
  MeshIntersector(const MeshIntersector&) = delete;
  MeshIntersector& operator=(const MeshIntersector&) = delete;

  // Replaces every mesh (builds the acceleration structure). Throws
  // fishmocap::Error on an invalid index or a ray-tracing library error.
  void SetMeshes(const std::vector<TriangleMesh>& meshes);

  // Axis-aligned bounds of every mesh (world frame), as given to SetMeshes.
  const std::vector<Eigen::AlignedBox3d>& bounds() const { return bounds_; }

  // The nearest hit along origin + s·direction (direction unit) for s in
  // (0, max_distance]; false when there is none. Thread-safe.
  bool Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double max_distance,
                 MeshHit* hit) const;

 private:
  struct State;
  std::unique_ptr<State> state_;
  std::vector<Eigen::AlignedBox3d> bounds_;
};

}  // namespace fishmocap
