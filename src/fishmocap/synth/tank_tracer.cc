#include "fishmocap/synth/tank_tracer.h"

#include <cmath>
#include <limits>

namespace fishmocap {

TankMedia::TankMedia(const Tank& tank) : tank_(tank) {
  const double t = tank.glass_thickness;
  const Eigen::Vector3d& s = tank.inner_size;
  planes_ = {{{-t, 0.0, s.x(), s.x() + t}, {-t, 0.0, s.y(), s.y() + t}, {-t, 0.0, tank.water_level, s.z()}}};
}

Medium TankMedia::At(const Eigen::Vector3d& p) const {
  const double t = tank_.glass_thickness;
  const Eigen::Vector3d& s = tank_.inner_size;
  const bool in_inner_column = p.x() > 0 && p.x() < s.x() && p.y() > 0 && p.y() < s.y() && p.z() > 0;
  if (in_inner_column) return p.z() < tank_.water_level ? Medium::kWater : Medium::kAir;
  const bool in_outer_box = p.x() > -t && p.x() < s.x() + t && p.y() > -t && p.y() < s.y() + t && p.z() > -t &&
                            p.z() < s.z();
  return in_outer_box ? Medium::kGlass : Medium::kAir;
}

double TankMedia::Index(Medium medium) const {
  switch (medium) {
    case Medium::kAir: return tank_.n_air;
    case Medium::kGlass: return tank_.n_glass;
    case Medium::kWater: return tank_.n_water;
  }
  return 1.0;
}

TraceResult TraceThroughTank(const TankMedia& media, const Ray3d& ray, const WaterSegmentVisitor& visit_water,
                             int max_faces) {
  constexpr double kStep = 1e-10;  // metres: how far across a face its far side is sampled
  TraceResult result;
  Eigen::Vector3d position = ray.origin;
  Eigen::Vector3d direction = ray.direction.normalized();
  Medium medium = media.At(position);
  for (; result.num_faces <= max_faces;) {
    // The nearest face plane ahead.
    double nearest = std::numeric_limits<double>::infinity();
    int axis_hit = -1;
    for (int axis = 0; axis < 3; ++axis) {
      if (direction(axis) == 0.0) continue;
      for (double plane : media.planes()[axis]) {
        const double distance = (plane - position(axis)) / direction(axis);
        if (distance > 1e-12 && distance < nearest) {
          nearest = distance;
          axis_hit = axis;
        }
      }
    }
    const PathSegment segment{position, direction, nearest, medium};
    result.last = segment;
    if (medium == Medium::kWater && visit_water && visit_water(segment)) {
      result.stopped = true;
      return result;
    }
    if (axis_hit < 0) return result;  // leaves everything
    const Eigen::Vector3d crossing = position + nearest * direction;
    Eigen::Vector3d across = crossing;
    across(axis_hit) += direction(axis_hit) > 0 ? kStep : -kStep;
    const Medium next = media.At(across);
    position = crossing;
    if (next == medium) continue;  // a plane of another face, not a boundary here
    ++result.num_faces;
    // Snell's law with the face normal pointing back along the ray.
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();
    normal(axis_hit) = direction(axis_hit) > 0 ? -1.0 : 1.0;
    const double ratio = media.Index(medium) / media.Index(next);
    const double cos_in = -normal.dot(direction);
    const double sin2_out = ratio * ratio * (1.0 - cos_in * cos_in);
    if (sin2_out > 1.0) {
      direction += 2.0 * cos_in * normal;  // total internal reflection
      ++result.num_total_reflections;
      continue;
    }
    direction = ratio * direction + (ratio * cos_in - std::sqrt(1.0 - sin2_out)) * normal;
    direction.normalize();
    medium = next;
  }
  return result;
}

}  // namespace fishmocap
