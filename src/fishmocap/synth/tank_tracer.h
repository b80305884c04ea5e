// Backward ray tracing through the tank: a ray leaves a camera in air and is
// followed through every glass wall, the bottom, the water and the water
// surface, refracted by Snell's law at each face and reflected at total
// internal reflection, until it hits a fish or leaves the tank.
//
// This is the independent check of the forward model: it knows the tank only
// as boxes of media (docs/conventions.md, world frame) and never uses the
// refractive camera's forward projection or the contour code.
#pragma once

#include <array>
#include <functional>

#include <Eigen/Core>

#include "fishmocap/geometry/ray.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

enum class Medium { kAir, kGlass, kWater };

// Media of a tank: water [0,W]×[0,D]×[0,level]; glass in the outer box
// [−t,W+t]×[−t,D+t]×[−t,H] outside the open inner box [0,W]×[0,D]×[0,∞); air
// elsewhere (also inside the tank above the water).
class TankMedia {
 public:
  explicit TankMedia(const Tank& tank);
  Medium At(const Eigen::Vector3d& point) const;
  double Index(Medium medium) const;
  const Tank& tank() const { return tank_; }

  // The planes bounding the media: x, y and z values (metres).
  const std::array<std::array<double, 4>, 3>& planes() const { return planes_; }

 private:
  Tank tank_;
  std::array<std::array<double, 4>, 3> planes_;
};

// One straight piece of a traced path.
struct PathSegment {
  Eigen::Vector3d start;
  Eigen::Vector3d direction;  // unit
  double length;              // metres; infinity for the last piece leaving the tank
  Medium medium;
};

// Called for every straight piece in the water, in order; returns true to stop
// the trace (a hit).
using WaterSegmentVisitor = std::function<bool(const PathSegment& segment)>;

struct TraceResult {
  bool stopped = false;            // a visitor returned true
  int num_faces = 0;               // faces crossed or reflected at
  int num_total_reflections = 0;
  PathSegment last;                // the piece where the trace ended
};

// Follows the ray through the tank. At most max_faces face events are followed.
TraceResult TraceThroughTank(const TankMedia& media, const Ray3d& ray, const WaterSegmentVisitor& visit_water,
                             int max_faces = 32);

// The next boundary between two media that a ray meets: planes of TankMedia
// that separate equal media (e.g. the plane x = 0 above the wall's top) are
// passed through. The building block of tracers that branch at faces (the
// photo renderer's Fresnel reflections).
struct FaceEvent {
  bool found = false;        // false: no boundary ahead, the ray leaves the tank for good
  double distance = 0.0;     // metres from the start along the unit direction
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   // the crossing, world frame
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit face normal, pointing back against the ray
  Medium next = Medium::kAir;                        // the medium beyond the face
};

// The first boundary of `media` along position + s·direction, s > 0
// (direction unit, `medium` the medium at the start).
FaceEvent FindNextFace(const TankMedia& media, const Eigen::Vector3d& position, const Eigen::Vector3d& direction,
                       Medium medium);

}  // namespace fishmocap
