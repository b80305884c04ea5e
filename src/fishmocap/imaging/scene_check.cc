#include "fishmocap/imaging/scene_check.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/imaging/draw.h"
#include "fishmocap/util/check.h"

namespace fishmocap {

Image8 DrawSceneCheck(const Scene& scene, int camera_index, const Image8& image) {
  const SceneCamera& camera = scene.cameras.at(camera_index);
  FISHMOCAP_CHECK(image.width == camera.pinhole.width() && image.height == camera.pinhole.height())
      << "the image is " << image.width << "x" << image.height << " but camera '" << camera.name << "' is "
      << camera.pinhole.width() << "x" << camera.pinhole.height();
  Image8 canvas(image.width, image.height, 3);
  for (size_t i = 0; i < static_cast<size_t>(image.width) * image.height; ++i) {
    for (int c = 0; c < 3; ++c) canvas.data[3 * i + c] = image.data[i * image.channels + (image.channels == 3 ? c : 0)];
  }
  const RefractiveCamera refractive = scene.MakeRefractiveCamera(camera_index);
  constexpr double kInset = 1e-6;  // keeps boundary points inside the water volume, metres
  const Eigen::Vector3d low = Eigen::Vector3d::Constant(kInset);
  const Eigen::Vector3d high =
      Eigen::Vector3d(scene.tank.inner_size.x(), scene.tank.inner_size.y(), scene.tank.water_level) - low;
  // A 3-D segment sampled every millimetre, drawn as visible runs.
  auto draw_segment = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Rgb& color, double width) {
    const int steps = std::max(2, static_cast<int>(std::ceil((b - a).norm() / 0.001)));
    std::vector<Eigen::Vector2d> run;
    for (int i = 0; i <= steps; ++i) {
      Eigen::Vector2d pixel;
      if (refractive.Project(a + (b - a) * (static_cast<double>(i) / steps), RefractionMethod::kExact, &pixel) ==
          Visibility::kOk) {
        run.push_back(pixel);
      } else {
        DrawPolyline(run, false, color, width, &canvas);
        run.clear();
      }
    }
    DrawPolyline(run, false, color, width, &canvas);
  };
  const Rgb kGrid{255, 0, 255}, kEdges{255, 220, 0}, kWaterLine{0, 230, 255};
  for (double x = 0.0; x <= high.x() + 1e-9; x += 0.01) {
    draw_segment({std::max(x, low.x()), high.y(), low.z()}, {std::max(x, low.x()), high.y(), high.z()}, kGrid, 1);
  }
  for (double z = 0.0; z <= high.z() + 1e-9; z += 0.01) {
    draw_segment({low.x(), high.y(), std::max(z, low.z())}, {high.x(), high.y(), std::max(z, low.z())}, kGrid, 1);
  }
  for (int axis = 0; axis < 3; ++axis) {
    for (int corner = 0; corner < 4; ++corner) {
      Eigen::Vector3d a, b;
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      a[axis] = low[axis];
      b[axis] = high[axis];
      a[u] = b[u] = (corner & 1) ? high[u] : low[u];
      a[v] = b[v] = (corner & 2) ? high[v] : low[v];
      const bool water_line = a.z() == high.z() && b.z() == high.z();
      draw_segment(a, b, water_line ? kWaterLine : kEdges, water_line ? 3 : 2);
    }
  }
  return canvas;
}

}  // namespace fishmocap
