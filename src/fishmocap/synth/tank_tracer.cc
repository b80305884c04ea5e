#include "fishmocap/synth/tank_tracer.h"

#include <algorithm>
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
  TraceResult result;
  Eigen::Vector3d position = ray.origin;
  Eigen::Vector3d direction = ray.direction.normalized();
  Medium medium = media.At(position);
  for (; result.num_faces <= max_faces;) {
    const FaceEvent face = FindNextFace(media, position, direction, medium);
    const PathSegment segment{position, direction,
                              face.found ? face.distance : std::numeric_limits<double>::infinity(), medium};
    result.last = segment;
    if (medium == Medium::kWater && visit_water && visit_water(segment)) {
      result.stopped = true;
      return result;
    }
    if (!face.found) return result;  // leaves everything
    ++result.num_faces;
    position = face.point;
    // Snell's law with the face normal pointing back along the ray.
    const double ratio = media.Index(medium) / media.Index(face.next);
    const double cos_in = -face.normal.dot(direction);
    const double sin2_out = ratio * ratio * (1.0 - cos_in * cos_in);
    if (sin2_out > 1.0) {
      direction += 2.0 * cos_in * face.normal;  // total internal reflection
      ++result.num_total_reflections;
      continue;
    }
    direction = ratio * direction + (ratio * cos_in - std::sqrt(1.0 - sin2_out)) * face.normal;
    direction.normalize();
    medium = face.next;
  }
  return result;
}

FaceEvent FindNextFace(const TankMedia& media, const Eigen::Vector3d& position, const Eigen::Vector3d& direction,
                       Medium medium) {
  constexpr double kStep = 1e-10;  // metres: how far across a plane its far side is sampled
  // Every plane ahead, nearest first; the first that separates two media is the face.
  struct Crossing {
    double distance;
    int axis;
  };
  std::array<Crossing, 12> crossings;
  int count = 0;
  for (int axis = 0; axis < 3; ++axis) {
    if (direction(axis) == 0.0) continue;
    const double inverse = 1.0 / direction(axis);
    for (double plane : media.planes()[axis]) {
      const double distance = (plane - position(axis)) * inverse;
      if (distance > 1e-12) crossings[count++] = {distance, axis};
    }
  }
  std::sort(crossings.begin(), crossings.begin() + count,
            [](const Crossing& a, const Crossing& b) { return a.distance < b.distance; });
  FaceEvent event;
  for (int i = 0; i < count; ++i) {
    const int axis = crossings[i].axis;
    const Eigen::Vector3d crossing = position + crossings[i].distance * direction;
    Eigen::Vector3d across = crossing;
    across(axis) += direction(axis) > 0 ? kStep : -kStep;
    const Medium next = media.At(across);
    if (next == medium) continue;
    event.found = true;
    event.distance = crossings[i].distance;
    event.point = crossing;
    event.normal = Eigen::Vector3d::Zero();
    event.normal(axis) = direction(axis) > 0 ? -1.0 : 1.0;
    event.next = next;
    return event;
  }
  return event;
}

}  // namespace fishmocap
