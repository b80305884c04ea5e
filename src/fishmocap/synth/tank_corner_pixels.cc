#include "fishmocap/synth/tank_corner_pixels.h"

#include <cmath>

#include "fishmocap/util/check.h"

namespace fishmocap {

Eigen::Vector2d LeastTimePixel(const Scene& scene, int camera, const Eigen::Vector3d& point_in_world) {
  const SceneCamera& view = scene.cameras.at(camera);
  if (view.view_through != ViewThrough::kWaterSurface) {
    FISHMOCAP_THROW("camera '" << view.name << "' looks through the " << ViewThroughName(view.view_through)
                               << ", not the water surface");
  }
  const Tank& tank = scene.tank;
  const Eigen::Vector3d center = view.cam_from_world.Inverse().translation;
  Eigen::Vector3d toward = point_in_world;
  if (tank.WaterVolume().contains(point_in_world)) {
    auto surface_point = [&](double s) {
      Eigen::Vector3d q = point_in_world + s * (center - point_in_world);
      q.z() = tank.water_level;
      return q;
    };
    auto optical_length = [&](double s) {
      const Eigen::Vector3d q = surface_point(s);
      return tank.n_air * (center - q).norm() + tank.n_water * (q - point_in_world).norm();
    };
    // The optical length is convex in s; golden sections shrink [0, 1] below 1e-15.
    const double ratio = (std::sqrt(5.0) - 1) / 2;
    double low = 0, high = 1;
    for (int i = 0; i < 80; ++i) {
      const double a = high - ratio * (high - low), b = low + ratio * (high - low);
      if (optical_length(a) < optical_length(b)) {
        high = b;
      } else {
        low = a;
      }
    }
    toward = surface_point(0.5 * (low + high));
  }
  return view.pinhole.ProjectDirection(Eigen::Vector3d(view.cam_from_world.rotation * (toward - center)));
}

TankPointPicks TankCornerPicks(const Scene& scene, int camera, const std::string& image) {
  const SceneCamera& view = scene.cameras.at(camera);
  TankPointPicks picks;
  picks.image = image;
  picks.width = view.pinhole.width();
  picks.height = view.pinhole.height();
  for (const TankCorner& corner : TankCorners(scene.tank)) {
    if ((view.cam_from_world * corner.point_in_world).z() <= 0) continue;
    const Eigen::Vector2d pixel = LeastTimePixel(scene, camera, corner.point_in_world);
    if (view.pinhole.IsInImage(pixel)) picks.points.push_back({corner.name, pixel});
  }
  return picks;
}

}  // namespace fishmocap
