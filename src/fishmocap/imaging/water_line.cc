#include "fishmocap/imaging/water_line.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// v of the water line in a column: the sub-pixel position of the strongest
// vertical gradient within +-radius rows of the predicted row.
std::optional<double> FindHorizontalEdge(const Image8& image, int column, double predicted_row, int radius) {
  const int centre = static_cast<int>(std::lround(predicted_row));
  double best = 0.0;
  int best_row = -1;
  auto gradient = [&](int row) {  // smoothed over 5 columns
    double sum = 0.0;
    for (int dx = -2; dx <= 2; ++dx) {
      const int x = std::clamp(column + dx, 0, image.width - 1);
      sum += image.At(x, std::clamp(row + 1, 0, image.height - 1)) - image.At(x, std::clamp(row - 1, 0, image.height - 1));
    }
    return std::abs(sum) / 10.0;
  };
  for (int row = std::max(1, centre - radius); row <= std::min(image.height - 2, centre + radius); ++row) {
    const double g = gradient(row);
    if (g > best) {
      best = g;
      best_row = row;
    }
  }
  if (best_row < 0 || best < 4.0) return std::nullopt;  // no edge of 4 grey levels per pixel
  const double below = gradient(best_row - 1), above = gradient(best_row + 1);
  const double curvature = below - 2 * best + above;
  const double offset = curvature < 0 ? 0.5 * (below - above) / curvature : 0.0;
  return best_row + std::clamp(offset, -0.5, 0.5);
}

// Resolution of a detected surface height, metres.
constexpr double kWaterLevelTolerance = 1e-7;

}  // namespace

double DetectWaterLevel(const Scene& scene, int camera_index, const Image8& image, const std::string& source) {
  const SceneCamera& camera = scene.cameras.at(camera_index);
  FISHMOCAP_CHECK(camera.view_through == ViewThrough::kFront)
      << source << ": water level detection needs a camera looking through the front window";
  // Project with the water filling the whole tank, so every height is "in water".
  Scene full = scene;
  full.tank.water_level = scene.tank.inner_size.z();
  const RefractiveCamera refractive = full.MakeRefractiveCamera(camera_index);
  auto row_of = [&](double x, double height, double* u) -> std::optional<double> {
    Eigen::Vector2d pixel;
    if (refractive.Project(Eigen::Vector3d(x, 1e-6, height), RefractionMethod::kExact, &pixel) != Visibility::kOk) {
      return std::nullopt;
    }
    *u = pixel.x();
    return pixel.y();
  };
  std::vector<double> heights;
  const double width = scene.tank.inner_size.x();
  for (int i = 0; i < 25; ++i) {
    const double x = width * (0.25 + 0.5 * i / 24.0);
    double u = 0.0;
    const std::optional<double> predicted = row_of(x, scene.tank.water_level, &u);
    if (!predicted) continue;
    const int column = static_cast<int>(std::lround(u));
    if (column < 2 || column >= image.width - 2) continue;
    const std::optional<double> observed = FindHorizontalEdge(image, column, *predicted, /*radius=*/60);
    if (!observed) continue;
    // Secant iterations on the height whose projection lands on the observed row.
    double h0 = scene.tank.water_level, h1 = scene.tank.water_level + 0.002;
    double u0 = 0, u1 = 0;
    std::optional<double> v0 = row_of(x, h0, &u0), v1 = row_of(x, h1, &u1);
    for (int iteration = 0; iteration < 20 && v0 && v1 && std::abs(h1 - h0) > kWaterLevelTolerance; ++iteration) {
      const double h2 = h1 + (*observed - *v1) * (h1 - h0) / (*v1 - *v0);
      h0 = h1;
      v0 = v1;
      h1 = std::clamp(h2, 0.0, scene.tank.inner_size.z());
      v1 = row_of(x, h1, &u1);
    }
    if (v1) heights.push_back(h1);
  }
  if (heights.size() < 5) {
    FISHMOCAP_THROW(source << ": no water line found on the front window near the predicted level "
                           << scene.tank.water_level << " m (found in " << heights.size() << " of 25 columns)");
  }
  std::nth_element(heights.begin(), heights.begin() + heights.size() / 2, heights.end());
  return heights[heights.size() / 2];
}

}  // namespace fishmocap
