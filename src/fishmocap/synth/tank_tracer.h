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

}  // namespace fishmocap
