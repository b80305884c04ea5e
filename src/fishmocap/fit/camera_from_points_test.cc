#include "fishmocap/fit/camera_from_points.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "fishmocap/scene/tank_points.h"
#include "fishmocap/synth/tank_corner_pixels.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// A wide shallow arena filmed from above, as labs film shoals: 1 m across,
// 5 cm of water in walls 8 cm high.
Tank Arena() {
  Tank tank;
  tank.inner_size = Eigen::Vector3d(1.0, 1.0, 0.08);
  tank.water_level = 0.05;
  return tank;
}

// A camera 2 m above the arena's middle, turned by `tilt` radians about the
// world x axis, looking down.
SceneCamera TopCamera(double tilt, double k1) {
  SceneCamera camera;
  PinholeCamera::Distortion distortion{};
  distortion[0] = k1;
  camera.pinhole = PinholeCamera(2048, 2048, 3800, 3800, 1023.5, 1023.5, distortion);
  // Looking down: camera z = world -z, camera x = world x, camera y = world y
  // (image v runs towards the back).
  const Eigen::Matrix3d down = (Eigen::Matrix3d() << 1, 0, 0, 0, -1, 0, 0, 0, -1).finished();
  const Eigen::Matrix3d cam_from_world = down * Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d center(0.5, 0.5 - 2.0 * std::sin(tilt), 2.05);
  camera.cam_from_world = Rigid3d(Eigen::Quaterniond(cam_from_world), -(cam_from_world * center));
  camera.view_through = ViewThrough::kWaterSurface;
  return camera;
}

// The true pixel of a point: Fermat's principle (synth), no code of the
// refractive camera.
Eigen::Vector2d FermatPixel(const Tank& tank, const SceneCamera& camera, const Eigen::Vector3d& point) {
  Scene scene;
  scene.tank = tank;
  scene.cameras = {camera};
  return LeastTimePixel(scene, 0, point);
}

std::vector<KnownPointObservation> Observe(const Tank& tank, const SceneCamera& camera, double noise_px,
                                           bool with_rim = true) {
  std::normal_distribution<double> noise(0.0, noise_px);
  std::vector<KnownPointObservation> points;
  for (const TankCorner& corner : TankCorners(tank)) {
    if (!with_rim && !corner.under_water) continue;
    const Eigen::Vector2d pixel = FermatPixel(tank, camera, corner.point_in_world);
    points.push_back({corner.name, corner.point_in_world,
                      pixel + Eigen::Vector2d(noise(testing::Random()), noise(testing::Random()))});
  }
  return points;
}

CameraFromPointsOptions Options() {
  CameraFromPointsOptions options;
  options.width = 2048;
  options.height = 2048;
  return options;
}

// The focal length, camera height and k1 of a camera above the arena from
// its eight inner corners picked with 0.3 px of noise: within 1 %, within
// 3σ of the truth, and the floor corners reproject within 1 px of their true
// (Fermat) pixels. Square-down and tilted by 10°, with k1 = -0.04.
TEST(EstimateCameraFromPoints, RecoversTopCameraFromFloorAndRimCorners) {
  const Tank tank = Arena();
  for (const double tilt : {0.0, Radians(10)}) {
    SCOPED_TRACE(tilt);
    const SceneCamera truth = TopCamera(tilt, -0.04);
    const std::vector<KnownPointObservation> points = Observe(tank, truth, 0.3);
    const CameraFromPointsResult result = EstimateCameraFromPoints(tank, points, Options());
    const double focal = result.camera.pinhole.fx();
    const Eigen::Vector3d center = result.camera.cam_from_world.Inverse().translation;
    const Eigen::Vector3d true_center = truth.cam_from_world.Inverse().translation;
    std::cout << "focal " << focal << " ± " << result.focal_sigma_px << " px, height " << center.z() << " ± "
              << result.center_sigma_m.z() << " m, k1 " << result.camera.pinhole.distortion()[0] << " ± "
              << result.k1_sigma << ", rms " << result.rms_px << " px\n";
    EXPECT_NEAR(focal, 3800, 0.01 * 3800);
    EXPECT_NEAR(focal, 3800, 3 * result.focal_sigma_px);
    EXPECT_NEAR(center.z(), true_center.z(), 0.01 * true_center.z());
    EXPECT_NEAR(center.z(), true_center.z(), 3 * result.center_sigma_m.z());
    if (tilt == 0) {
      // The corners lie at two image radii: k1 trades against f and the
      // height, so it is held at 0 (the 1 % bounds above hold all the same).
      EXPECT_EQ(result.camera.pinhole.distortion()[0], 0.0);
      ASSERT_EQ(result.notes.size(), 1u);
      EXPECT_NE(result.notes[0].find("k1 held at 0"), std::string::npos);
    } else {
      EXPECT_TRUE(result.notes.empty());
      EXPECT_NEAR(result.camera.pinhole.distortion()[0], -0.04, 3 * result.k1_sigma);
    }
    EXPECT_EQ(result.camera.view_through, ViewThrough::kWaterSurface);
    EXPECT_LT(result.rms_px, 1.0);
    const RefractiveCamera estimated(result.camera.pinhole, result.camera.cam_from_world,
                                     MakeInterface(tank, result.camera.view_through));
    for (const TankCorner& corner : TankCorners(tank)) {
      if (!corner.under_water) continue;
      Eigen::Vector3d direction;
      ASSERT_TRUE(estimated.AirRayDirection(corner.point_in_world, RefractionMethod::kExact, &direction));
      const Eigen::Vector2d pixel =
          result.camera.pinhole.ProjectDirection(Eigen::Vector3d(result.camera.cam_from_world.rotation * direction));
      EXPECT_LT((pixel - FermatPixel(tank, truth, corner.point_in_world)).norm(), 1.0) << corner.name;
    }
  }
}

// Without noise the estimate is the truth (the model is the world's): the
// residuals vanish and the camera is recovered to 1e-6 relative.
TEST(EstimateCameraFromPoints, IsExactWithoutNoise) {
  const Tank tank = Arena();
  const SceneCamera truth = TopCamera(0.2, 0.0);
  CameraFromPointsOptions options = Options();
  options.estimate_principal_point = true;
  std::vector<KnownPointObservation> points = Observe(tank, truth, 0.0);
  const CameraFromPointsResult result = EstimateCameraFromPoints(tank, points, options);
  EXPECT_LT(result.rms_px, 1e-4);
  EXPECT_NEAR(result.camera.pinhole.fx(), 3800, 3800 * 1e-6);
  EXPECT_NEAR(result.camera.pinhole.cx(), 1023.5, 1e-3);
  EXPECT_LT((result.camera.cam_from_world.Inverse().translation - truth.cam_from_world.Inverse().translation).norm(),
            1e-6);
}

// Too few points, points on no common plane, and a square-down camera that
// sees only the floor (focal length and height trade against each other)
// are one-line errors that say what to pick.
TEST(EstimateCameraFromPoints, RejectsTooFewAndDegeneratePoints) {
  const Tank tank = Arena();
  const SceneCamera truth = TopCamera(0.0, 0.0);
  std::vector<KnownPointObservation> points = Observe(tank, truth, 0.3);
  const std::vector<KnownPointObservation> four(points.begin(), points.begin() + 4);
  EXPECT_THROW(
      {
        try {
          EstimateCameraFromPoints(tank, four, Options());
        } catch (const Error& error) {
          EXPECT_NE(std::string(error.what()).find("pick at least"), std::string::npos) << error.what();
          throw;
        }
      },
      Error);
  // Three floor and three rim corners: no four on one plane.
  std::vector<KnownPointObservation> six(points.begin(), points.begin() + 3);
  six.insert(six.end(), points.begin() + 4, points.begin() + 7);
  EXPECT_THROW(EstimateCameraFromPoints(tank, six, Options()), Error);
  CameraFromPointsOptions fixed_k1 = Options();
  fixed_k1.estimate_k1 = false;
  EXPECT_THROW(
      {
        try {
          EstimateCameraFromPoints(tank, Observe(tank, truth, 0.3, /*with_rim=*/false), fixed_k1);
        } catch (const Error& error) {
          EXPECT_NE(std::string(error.what()).find("floor and the rim"), std::string::npos) << error.what();
          throw;
        }
      },
      Error);
}

}  // namespace
}  // namespace fishmocap
