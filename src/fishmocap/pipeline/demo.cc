#include "fishmocap/pipeline/demo.h"

#include <algorithm>
#include <iomanip>
#include <random>

#include "fishmocap/util/timer.h"

namespace fishmocap {
namespace {

SceneCamera MakeCamera(const std::string& name, const Eigen::Matrix3d& cam_from_world_rotation,
                       const Eigen::Vector3d& center_in_world, ViewThrough view_through) {
  SceneCamera camera;
  camera.name = name;
  camera.pinhole = PinholeCamera(1920, 1080, 1400.0, 1400.0, 959.5, 539.5,
                                 {-0.05, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0});
  const Eigen::Quaterniond rotation(cam_from_world_rotation);
  camera.cam_from_world = Rigid3d(rotation, -(rotation * center_in_world));
  camera.view_through = view_through;
  return camera;
}

}  // namespace

Scene DefaultScene() {
  Scene scene;  // Tank defaults are the reference dataset 1 tank.
  Eigen::Matrix3d front;  // rows: camera x, y, z axes in the world frame
  front << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  Eigen::Matrix3d top;
  top << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  scene.cameras.push_back(MakeCamera("front", front, {0.13, -0.31, 0.085}, ViewThrough::kFront));
  scene.cameras.push_back(MakeCamera("top", top, {0.13, 0.09, 0.60}, ViewThrough::kWaterSurface));
  return scene;
}

void RunDemo(std::ostream& out) {
  const Scene scene = DefaultScene();
  out << DescribeScene(scene) << "\n";
  constexpr int kPoints = 20000;
  std::mt19937_64 random(1);
  const Eigen::AlignedBox3d water = scene.tank.WaterVolume();
  std::vector<Eigen::Vector3d> points(kPoints);
  for (Eigen::Vector3d& point : points) {
    for (int i = 0; i < 3; ++i) {
      point(i) = std::uniform_real_distribution<double>(water.min()(i), water.max()(i))(random);
    }
  }
  out << "Projection of " << kPoints << " random points in the water: how far each model's\n"
      << "pixel lands from the exact refraction, and how fast it runs.\n\n";
  out << std::left << std::setw(8) << "camera" << std::setw(8) << "method" << std::right << std::setw(10)
      << "visible" << std::setw(14) << "mean px" << std::setw(14) << "max px" << std::setw(14) << "points/s\n";
  for (int index = 0; index < static_cast<int>(scene.cameras.size()); ++index) {
    const RefractiveCamera camera = scene.MakeRefractiveCamera(index);
    std::vector<Eigen::Vector2d> exact(kPoints);
    std::vector<bool> exact_ok(kPoints);
    for (int i = 0; i < kPoints; ++i) {
      exact_ok[i] = camera.Project(points[i], RefractionMethod::kExact, &exact[i]) == Visibility::kOk;
    }
    for (RefractionMethod method : {RefractionMethod::kExact, RefractionMethod::kPaper, RefractionMethod::kNone}) {
      int visible = 0, compared = 0;
      double sum = 0.0, max = 0.0;
      Timer timer;
      std::vector<Eigen::Vector2d> pixels(kPoints);
      std::vector<bool> ok(kPoints);
      for (int i = 0; i < kPoints; ++i) {
        ok[i] = camera.Project(points[i], method, &pixels[i]) == Visibility::kOk;
      }
      const double seconds = timer.ElapsedSeconds();
      for (int i = 0; i < kPoints; ++i) {
        visible += ok[i];
        if (ok[i] && exact_ok[i]) {
          const double error = (pixels[i] - exact[i]).norm();
          sum += error;
          max = std::max(max, error);
          ++compared;
        }
      }
      out << std::left << std::setw(8) << scene.cameras[index].name << std::setw(8) << RefractionMethodName(method)
          << std::right << std::setw(10) << visible << std::setw(14) << std::setprecision(4) << std::scientific
          << (compared ? sum / compared : 0.0) << std::setw(14) << max << std::setw(13) << std::fixed
          << std::setprecision(0) << kPoints / seconds << "\n";
    }
  }
  out << "\nThe demo grows into the full synthesise -> capture -> evaluate run as those stages land.\n";
}

}  // namespace fishmocap
