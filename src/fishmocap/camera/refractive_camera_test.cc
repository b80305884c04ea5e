#include "fishmocap/camera/refractive_camera.h"

#include <cstdio>
#include <cstdlib>
#include <map>
#include <vector>

#include <ceres/ceres.h>
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

#ifndef FISHMOCAP_FERMAT_POINTS
#define FISHMOCAP_FERMAT_POINTS 100000
#endif

namespace fishmocap {
namespace {

using testing::Uniform;

// The three kinds of camera of the issue, each close to its interface so that
// air-side angles reach 80 degrees. The interfaces are built here by hand from
// the conventions (not by the scene module).
enum class CameraKind { kFrontWindow, kSideWindow, kWaterSurface };

struct TestRig {
  RefractiveCamera camera;
  Eigen::Vector3d tangent_u, tangent_v;  // in-plane axes of the interface
};

Eigen::Matrix3d LookingAlong(const Eigen::Vector3d& forward, const Eigen::Vector3d& down_hint) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d y = (down_hint - down_hint.dot(z) * z).normalized();
  Eigen::Matrix3d rows;
  rows.row(0) = y.cross(z);
  rows.row(1) = y;
  rows.row(2) = z;
  return rows;
}

TestRig MakeRig(CameraKind kind, double distance_to_glass, bool with_apertures,
                const PinholeCamera::Distortion& distortion = {}) {
  FlatInterface face;
  face.n_air = 1.0;
  face.n_glass = 1.49;
  face.n_water = 1.333;
  Eigen::Vector3d center = Eigen::Vector3d::Zero(), tangent_u = Eigen::Vector3d::UnitX(),
                  tangent_v = Eigen::Vector3d::UnitY();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  switch (kind) {
    case CameraKind::kFrontWindow:  // water at y > 0, glass y in [-t, 0]
      face.normal = -Eigen::Vector3d::UnitY();
      face.inner_offset = 0.0;
      face.glass_thickness = 0.004;
      center = Eigen::Vector3d(0.13, -0.004 - distance_to_glass, 0.08);
      rotation = LookingAlong(Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitZ());
      tangent_u = Eigen::Vector3d::UnitX();
      tangent_v = Eigen::Vector3d::UnitZ();
      face.water_volume = Eigen::AlignedBox3d(Eigen::Vector3d(-2, 0, -2), Eigen::Vector3d(2, 2, 2));
      break;
    case CameraKind::kSideWindow:  // right wall: water at x < 0.26, glass x in [0.26, 0.266]
      face.normal = Eigen::Vector3d::UnitX();
      face.inner_offset = 0.26;
      face.glass_thickness = 0.006;
      center = Eigen::Vector3d(0.266 + distance_to_glass, 0.09, 0.07);
      rotation = LookingAlong(Eigen::Vector3d(-1, 0.3, -0.1), -Eigen::Vector3d::UnitZ());
      tangent_u = Eigen::Vector3d::UnitY();
      tangent_v = Eigen::Vector3d::UnitZ();
      face.water_volume = Eigen::AlignedBox3d(Eigen::Vector3d(-2, -2, -2), Eigen::Vector3d(0.26, 2, 2));
      break;
    case CameraKind::kWaterSurface:  // water below z = 0.15, no glass
      face.normal = Eigen::Vector3d::UnitZ();
      face.inner_offset = 0.15;
      face.glass_thickness = 0.0;
      center = Eigen::Vector3d(0.13, 0.09, 0.15 + distance_to_glass);
      rotation = LookingAlong(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY());
      tangent_u = Eigen::Vector3d::UnitX();
      tangent_v = Eigen::Vector3d::UnitY();
      face.water_volume = Eigen::AlignedBox3d(Eigen::Vector3d(-2, -2, -2), Eigen::Vector3d(2, 2, 0.15));
      break;
  }
  if (with_apertures) {  // the inner face within a 26 × 15 cm pane
    ApertureRectangle pane;
    pane.height = 0.0;
    pane.axis_u = tangent_u;
    pane.axis_v = tangent_v;
    const double u0 = tangent_u.dot(center) - 0.13, v0 = tangent_v.dot(center) - 0.075;
    pane.u_min = u0;
    pane.u_max = u0 + 0.26;
    pane.v_min = v0;
    pane.v_max = v0 + 0.15;
    face.apertures[face.num_apertures++] = pane;
  }
  const PinholeCamera pinhole(1920, 1080, 1400, 1400, 959.5, 539.5, distortion);
  const Eigen::Quaterniond q(rotation);
  return {RefractiveCamera(pinhole, Rigid3d(q, -(q * center)), face), tangent_u, tangent_v};
}

// Fermat's principle, an independent formulation: light takes a path of
// stationary optical length n_air |P1 - C| + n_glass |P2 - P1| + n_water |S - P2|
// over the crossing points P1 (outer face) and P2 (inner face), each free in 2-D
// on its plane. The stationarity conditions (the gradient of the optical length
// in the four plane coordinates) are solved by Ceres.
struct OpticalPathGradient {
  Eigen::Vector3d camera, point, outer_origin, inner_origin, tangent_u, tangent_v;
  double n_air, n_glass, n_water;
  bool has_glass;

  template <typename T>
  bool operator()(const T* const outer, const T* const inner, T* residuals) const {
    using Vec = Eigen::Matrix<T, 3, 1>;
    const Vec u = tangent_u.cast<T>(), v = tangent_v.cast<T>();
    const Vec p2 = inner_origin.cast<T>() + inner[0] * u + inner[1] * v;
    const Vec to_point = (point.cast<T>() - p2).normalized();
    if (!has_glass) {
      const Vec from_camera = (p2 - camera.cast<T>()).normalized();
      const Vec gradient = T(n_air) * from_camera - T(n_water) * to_point;
      residuals[0] = gradient.dot(u);
      residuals[1] = gradient.dot(v);
      residuals[2] = outer[0];
      residuals[3] = outer[1];
      return true;
    }
    const Vec p1 = outer_origin.cast<T>() + outer[0] * u + outer[1] * v;
    const Vec from_camera = (p1 - camera.cast<T>()).normalized();
    const Vec in_glass = (p2 - p1).normalized();
    const Vec gradient_outer = T(n_air) * from_camera - T(n_glass) * in_glass;
    const Vec gradient_inner = T(n_glass) * in_glass - T(n_water) * to_point;
    residuals[0] = gradient_outer.dot(u);
    residuals[1] = gradient_outer.dot(v);
    residuals[2] = gradient_inner.dot(u);
    residuals[3] = gradient_inner.dot(v);
    return true;
  }
};

// The direction from the camera centre to the first crossing of Fermat's path.
Eigen::Vector3d FermatAirDirection(const TestRig& rig, const Eigen::Vector3d& point) {
  const FlatInterface& face = rig.camera.interface();
  const Eigen::Vector3d camera = rig.camera.center_in_world();
  OpticalPathGradient gradient{camera,
                               point,
                               Eigen::Vector3d::Zero(),
                               Eigen::Vector3d::Zero(),
                               rig.tangent_u,
                               rig.tangent_v,
                               face.n_air,
                               face.n_glass,
                               face.n_water,
                               face.glass_thickness > 0};
  // Plane origins: the feet of the camera centre on each face.
  const double camera_height = face.normal.dot(camera) - face.inner_offset;
  gradient.inner_origin = camera - camera_height * face.normal;
  gradient.outer_origin = gradient.inner_origin + face.glass_thickness * face.normal;
  // Start from the straight line.
  const double point_height = face.normal.dot(point) - face.inner_offset;
  const Eigen::Vector3d straight = point - camera;
  const auto start = [&](double height, const Eigen::Vector3d& origin, double* xy) {
    const Eigen::Vector3d crossing = camera + ((camera_height - height) / (camera_height - point_height)) * straight;
    xy[0] = (crossing - origin).dot(rig.tangent_u);
    xy[1] = (crossing - origin).dot(rig.tangent_v);
  };
  double outer[2], inner[2];
  start(face.glass_thickness, gradient.outer_origin, outer);
  start(0.0, gradient.inner_origin, inner);
  ceres::Problem problem;
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<OpticalPathGradient, 4, 2, 2>(new OpticalPathGradient(gradient)),
                           nullptr, outer, inner);
  ceres::Solver::Options options;
  options.max_num_iterations = 200;
  options.function_tolerance = 0.0;
  options.parameter_tolerance = 1e-16;
  options.gradient_tolerance = 0.0;
  options.linear_solver_type = ceres::DENSE_QR;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const Eigen::Vector3d first = face.glass_thickness > 0
                                    ? Eigen::Vector3d(gradient.outer_origin + outer[0] * rig.tangent_u + outer[1] * rig.tangent_v)
                                    : Eigen::Vector3d(gradient.inner_origin + inner[0] * rig.tangent_u + inner[1] * rig.tangent_v);
  return first - camera;
}

// A random point in the water seen at an air-side angle up to ~80 degrees; one
// in ten within 1 mm of the inner face.
Eigen::Vector3d RandomPoint(const TestRig& rig, double max_depth) {
  const FlatInterface& face = rig.camera.interface();
  const Eigen::Vector3d camera = rig.camera.center_in_world();
  const double depth = Uniform(0, 1) < 0.1 ? Uniform(0.0, 0.001) : Uniform(0.0, max_depth);
  const double camera_height = face.normal.dot(camera) - face.inner_offset;
  // Air angle up to 80 degrees: lateral offset up to the air part's reach plus
  // what the glass and water add.
  const double reach = (camera_height - face.glass_thickness) * std::tan(Radians(80.0)) + depth + 0.004;
  const double angle = Uniform(0, 2 * kPi);
  const double lateral = reach * std::sqrt(Uniform(0, 1));
  return camera - (camera_height + depth) * face.normal +
         lateral * (std::cos(angle) * rig.tangent_u + std::sin(angle) * rig.tangent_v);
}

// Pixel discrepancy between two air directions, measured without the image
// bounds (far off-axis points have pixels outside the image).
double PixelDistance(const RefractiveCamera& camera, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Matrix3d rotation = camera.cam_from_world().rotation.toRotationMatrix();
  const Eigen::Vector3d a_cam = rotation * a, b_cam = rotation * b;
  // Compare in a virtual camera looking along the ray, so that the error in
  // pixels is f × angle whatever the real camera's orientation.
  const double angle = std::atan2(a_cam.cross(b_cam).norm(), a_cam.dot(b_cam));
  return camera.pinhole().fx() * angle;
}

double AirAngleDegrees(const RefractiveCamera& camera, const Eigen::Vector3d& direction) {
  return Degrees(std::acos(-camera.interface().normal.dot(direction.normalized())));
}

std::string CameraKindName(const ::testing::TestParamInfo<CameraKind>& info) {
  static const char* const kNames[] = {"FrontWindow", "SideWindow", "WaterSurface"};
  return kNames[static_cast<int>(info.param)];
}

class RefractionAccuracy : public ::testing::TestWithParam<CameraKind> {};

TEST_P(RefractionAccuracy, ExactAgreesWithFermatsPrinciple) {
  const TestRig rig = MakeRig(GetParam(), /*distance_to_glass=*/0.05, /*with_apertures=*/false);
  const int num_points = FISHMOCAP_FERMAT_POINTS;
  double max_exact = 0.0, sum_paper = 0.0, max_paper = 0.0, max_angle = 0.0;
  int compared = 0;
  std::vector<Eigen::Vector3d> points, fermat_directions;
  // Random points until num_points of them are seen at up to 80 degrees.
  for (int drawn = 0; compared < num_points; ++drawn) {
    ASSERT_LT(drawn, 2 * num_points) << "too few points within 80 degrees";
    const Eigen::Vector3d point = RandomPoint(rig, /*max_depth=*/0.3);
    const Eigen::Vector3d fermat = FermatAirDirection(rig, point);
    Eigen::Vector3d exact, paper;
    ASSERT_TRUE(rig.camera.AirRayDirection(point, RefractionMethod::kExact, &exact));
    ASSERT_TRUE(rig.camera.AirRayDirection(point, RefractionMethod::kPaper, &paper));
    const double angle = AirAngleDegrees(rig.camera, fermat);
    if (angle > 80.0) continue;
    points.push_back(point);
    fermat_directions.push_back(fermat);
    ++compared;
    max_angle = std::max(max_angle, angle);
    const double exact_error = PixelDistance(rig.camera, exact, fermat);
    max_exact = std::max(max_exact, exact_error);
    const double paper_error = PixelDistance(rig.camera, paper, fermat);
    sum_paper += paper_error;
    max_paper = std::max(max_paper, paper_error);
    ASSERT_LE(exact_error, 1e-6) << "point " << point.transpose() << " at " << angle << " degrees";
  }
  std::printf("[ figures  ] %d points up to %.1f deg in air: exact max %.3g px; paper mean %.3g px, max %.3g px\n",
              compared, max_angle, max_exact, sum_paper / compared, max_paper);
  // The batch solver (SIMD lanes) on the same points.
  std::vector<Eigen::Vector3d> directions(points.size());
  std::vector<char> ok(points.size());
  rig.camera.AirRayDirections(points.data(), int(points.size()), RefractionMethod::kExact, directions.data(),
                              ok.data());
  double max_batch = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    ASSERT_TRUE(ok[i]);
    max_batch = std::max(max_batch, PixelDistance(rig.camera, directions[i], fermat_directions[i]));
  }
  std::printf("[ figures  ] batch exact max %.3g px\n", max_batch);
  EXPECT_LE(max_batch, 1e-6);
  EXPECT_GT(max_angle, 79.0);
}

INSTANTIATE_TEST_SUITE_P(Cameras, RefractionAccuracy,
                         ::testing::Values(CameraKind::kFrontWindow, CameraKind::kSideWindow,
                                           CameraKind::kWaterSurface),
                         CameraKindName);

TEST(RefractiveCamera, Nominal) {
  // On the normal through the camera centre the ray is straight.
  const TestRig rig = MakeRig(CameraKind::kWaterSurface, 0.4, false);
  Eigen::Vector2d pixel;
  ASSERT_EQ(rig.camera.Project(Eigen::Vector3d(0.13, 0.09, 0.05), RefractionMethod::kExact, &pixel), Visibility::kOk);
  EXPECT_NEAR(pixel.x(), 959.5, 1e-9);
  EXPECT_NEAR(pixel.y(), 539.5, 1e-9);
}

TEST(RefractiveCamera, RoundTripPixelRayPointPixel) {
  const PinholeCamera::Distortion distortion = {-0.08, 0.02, 0.0005, -0.0003, 0.0, 0, 0, 0};
  for (CameraKind kind : {CameraKind::kFrontWindow, CameraKind::kSideWindow, CameraKind::kWaterSurface}) {
    const TestRig rig = MakeRig(kind, 0.3, false, distortion);
    double max_error = 0.0;
    for (int trial = 0; trial < 20000; ++trial) {
      const Eigen::Vector2d pixel(Uniform(0, 1919), Uniform(0, 1079));
      Ray3d ray;
      ASSERT_EQ(rig.camera.BackProject(pixel, RefractionMethod::kExact, &ray), Visibility::kOk);
      EXPECT_NEAR(rig.camera.interface().normal.dot(ray.origin) - rig.camera.interface().inner_offset, 0.0, 1e-12);
      const Eigen::Vector3d point = ray.At(Uniform(0.0, 0.3));
      Eigen::Vector2d reprojected;
      ASSERT_EQ(rig.camera.Project(point, RefractionMethod::kExact, &reprojected), Visibility::kOk);
      max_error = std::max(max_error, (reprojected - pixel).norm());
    }
    std::printf("[ figures  ] round trip max %.3g px\n", max_error);
    EXPECT_LE(max_error, 1e-6);
  }
}

TEST(RefractiveCamera, JacobianMatchesCentralDifferences) {
  for (RefractionMethod method : {RefractionMethod::kExact, RefractionMethod::kNone}) {
    for (CameraKind kind : {CameraKind::kFrontWindow, CameraKind::kSideWindow, CameraKind::kWaterSurface}) {
      const TestRig rig = MakeRig(kind, 0.3, false, {-0.08, 0.02, 0.0005, -0.0003, 0.0, 0, 0, 0});
      for (int trial = 0; trial < 300; ++trial) {
        Ray3d ray;
        ASSERT_EQ(rig.camera.BackProject({Uniform(50, 1870), Uniform(50, 1030)}, RefractionMethod::kExact, &ray),
                  Visibility::kOk);
        const Eigen::Vector3d point = ray.At(Uniform(0.001, 0.25));
        Eigen::Vector2d pixel;
        Eigen::Matrix<double, 2, 3> jacobian;
        ASSERT_EQ(rig.camera.ProjectWithJacobian(point, method, &pixel, &jacobian), Visibility::kOk);
        constexpr double kStep = 1e-6;  // metres
        for (int axis = 0; axis < 3; ++axis) {
          Eigen::Vector2d plus, minus;
          ASSERT_EQ(rig.camera.Project(point + kStep * Eigen::Vector3d::Unit(axis), method, &plus), Visibility::kOk);
          ASSERT_EQ(rig.camera.Project(point - kStep * Eigen::Vector3d::Unit(axis), method, &minus), Visibility::kOk);
          const Eigen::Vector2d central = (plus - minus) / (2 * kStep);
          EXPECT_LT((jacobian.col(axis) - central).norm(), 1e-5 * (1.0 + central.norm()))
              << "axis " << axis << " method " << RefractionMethodName(method);
        }
      }
    }
  }
}

TEST(RefractiveCamera, CeresJetsPassThroughTheTemplatedProjection) {
  const TestRig rig = MakeRig(CameraKind::kFrontWindow, 0.3, false, {-0.08, 0.02, 0.0005, -0.0003, 0.0, 0, 0, 0});
  const Eigen::Vector3d point(0.1, 0.05, 0.07);
  Eigen::Vector2d pixel;
  Eigen::Matrix<double, 2, 3> jacobian;
  ASSERT_EQ(rig.camera.ProjectWithJacobian(point, RefractionMethod::kExact, &pixel, &jacobian), Visibility::kOk);
  using Jet = ceres::Jet<double, 3>;
  const Eigen::Matrix<Jet, 3, 1> jet_point(Jet(point.x(), 0), Jet(point.y(), 1), Jet(point.z(), 2));
  const Eigen::Vector3d from_center = point - rig.camera.center_in_world();
  const Eigen::Vector3d& normal = rig.camera.interface().normal;
  const double along = from_center.dot(normal);
  const double camera_height = normal.dot(rig.camera.center_in_world()) - rig.camera.interface().inner_offset;
  const double u = rig.camera.SolveAirTangent((from_center - along * normal).norm(), -(along + camera_height));
  const Eigen::Matrix<Jet, 2, 1> jet_pixel = rig.camera.ProjectExact(jet_point, u);
  for (int row = 0; row < 2; ++row) {
    EXPECT_NEAR(jet_pixel(row).a, pixel(row), 1e-9);
    for (int col = 0; col < 3; ++col) EXPECT_NEAR(jet_pixel(row).v(col), jacobian(row, col), 1e-6);
  }
}

TEST(RefractiveCamera, ExplicitFailures) {
  const TestRig rig = MakeRig(CameraKind::kFrontWindow, 0.3, /*with_apertures=*/true);
  Eigen::Vector2d pixel(-7, -7);
  // Outside the water (in front of the window).
  EXPECT_EQ(rig.camera.Project({0.13, -0.01, 0.08}, RefractionMethod::kExact, &pixel), Visibility::kNotInWater);
  // Far to the side: the path crosses the inner face outside the pane.
  EXPECT_EQ(rig.camera.Project({0.6, 0.05, 0.08}, RefractionMethod::kExact, &pixel), Visibility::kOutsideAperture);
  // Within the pane but outside the field of view of a camera 2 cm from the glass.
  const TestRig close = MakeRig(CameraKind::kFrontWindow, 0.02, /*with_apertures=*/true);
  EXPECT_EQ(close.camera.Project({0.25, 0.001, 0.08}, RefractionMethod::kExact, &pixel), Visibility::kOutsideImage);
  EXPECT_EQ(pixel, Eigen::Vector2d(-7, -7)) << "a failed projection must not write a pixel";
  // A camera looking away from the window sees its points behind it.
  FlatInterface face = rig.camera.interface();
  const Eigen::Quaterniond away(LookingAlong(-Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitZ()));
  const RefractiveCamera backwards(rig.camera.pinhole(), Rigid3d(away, -(away * rig.camera.center_in_world())), face);
  EXPECT_EQ(backwards.Project({0.13, 0.05, 0.08}, RefractionMethod::kExact, &pixel), Visibility::kBehindCamera);
  // Back-projection of an edge pixel whose ray misses the 26 cm pane.
  Ray3d ray;
  EXPECT_EQ(rig.camera.BackProject({0.0, 539.5}, RefractionMethod::kExact, &ray), Visibility::kOutsideAperture);
  EXPECT_EQ(rig.camera.BackProject({959.5, 539.5}, RefractionMethod::kExact, &ray), Visibility::kOk);
}

// ProjectPoints, AirRayDirections, AirRayPixels and ProjectionJacobians (SIMD
// lanes) against Project, AirRayDirection, the pinhole and ProjectionJacobian
// point by point, over points that reach every status: in and
// out of the water, outside the pane, off the image, behind the camera. The
// count is not a multiple of any lane count, so partial chunks are covered.
TEST(RefractiveCamera, BatchProjectionAgreesWithProjectPointByPoint) {
  const char* requested = std::getenv("FISHMOCAP_SIMD");
  std::printf("[ figures  ] batch instruction set: %s\n", RefractiveCamera::BatchInstructionSet());
  if (requested != nullptr && std::string(requested) == "baseline") {
    ASSERT_STREQ(RefractiveCamera::BatchInstructionSet(), "baseline");
  }
  const PinholeCamera::Distortion rational = {-0.08, 0.02, 0.0005, -0.0003, 0.001, 0.01, -0.002, 0.0005};
  std::map<Visibility, int> seen;
  int seen_in_view[2] = {0, 0};
  for (CameraKind kind : {CameraKind::kFrontWindow, CameraKind::kSideWindow, CameraKind::kWaterSurface}) {
    for (bool looking_away : {false, true}) {
      const TestRig rig = MakeRig(kind, 0.05, /*with_apertures=*/true, rational);
      RefractiveCamera camera = rig.camera;
      if (looking_away) {
        const Eigen::Quaterniond away(Eigen::AngleAxisd(kPi, rig.tangent_u) * rig.camera.cam_from_world().rotation);
        camera = RefractiveCamera(rig.camera.pinhole(), Rigid3d(away, -(away * rig.camera.center_in_world())),
                                  rig.camera.interface());
      }
      constexpr int kCount = 5003;
      std::vector<Eigen::Vector3d> points(kCount);
      for (Eigen::Vector3d& point : points) {
        point = camera.center_in_world() + Eigen::Vector3d(Uniform(-0.6, 0.6), Uniform(-0.6, 0.6), Uniform(-0.6, 0.6));
      }
      for (RefractionMethod method : {RefractionMethod::kExact, RefractionMethod::kNone, RefractionMethod::kPaper}) {
        // Empty batches touch nothing.
        camera.ProjectPoints(nullptr, 0, method, nullptr, nullptr);
        camera.AirRayDirections(nullptr, 0, method, nullptr, nullptr);
        camera.AirRayPixels(nullptr, 0, method, nullptr, nullptr, nullptr);
        std::vector<Eigen::Vector2d> pixels(kCount);
        std::vector<Visibility> visibility(kCount);
        camera.ProjectPoints(points.data(), kCount, method, pixels.data(), visibility.data());
        std::vector<Eigen::Vector3d> directions(kCount);
        std::vector<char> ok(kCount);
        camera.AirRayDirections(points.data(), kCount, method, directions.data(), ok.data());
        std::vector<Eigen::Vector3d> ray_directions(kCount);
        std::vector<Eigen::Vector2d> ray_pixels(kCount);
        std::vector<char> ray_in_view(kCount);
        camera.AirRayPixels(points.data(), kCount, method, ray_directions.data(), ray_pixels.data(),
                            ray_in_view.data());
        for (int i = 0; i < kCount; ++i) {
          if (ok[i]) {
            ASSERT_EQ(ray_directions[i], directions[i]);
          }
        }
        double max_difference = 0.0;
        for (int i = 0; i < kCount; ++i) {
          Eigen::Vector2d pixel;
          const Visibility expected = camera.Project(points[i], method, &pixel);
          ASSERT_EQ(visibility[i], expected) << "point " << i << " method " << RefractionMethodName(method);
          ++seen[expected];
          if (expected == Visibility::kOk) {
            max_difference = std::max(max_difference, (pixels[i] - pixel).norm());
          } else {
            EXPECT_TRUE(pixels[i].array().isNaN().all());
          }
          Eigen::Vector3d direction;
          ASSERT_EQ(ok[i] != 0, camera.AirRayDirection(points[i], method, &direction));
          if (ok[i]) {
            EXPECT_LE((directions[i] - direction).norm(), 1e-12 * direction.norm());
          }
          // AirRayPixels: the pinhole pixel of the direction where it points
          // forward and lies in the distortion domain.
          const Eigen::Vector3d in_cam = camera.cam_from_world().rotation * direction;
          const bool in_view =
              ok[i] && in_cam.z() > 0.0 && camera.pinhole().IsInDistortionDomain(in_cam.hnormalized());
          ASSERT_EQ(ray_in_view[i] != 0, in_view) << "point " << i;
          ++seen_in_view[in_view];
          if (in_view) {
            EXPECT_LE((ray_pixels[i] - camera.pinhole().ProjectDirection(in_cam)).norm(), 1e-9);
          } else {
            EXPECT_TRUE(ray_pixels[i].array().isNaN().all());
          }
        }
        EXPECT_LE(max_difference, 1e-9) << RefractionMethodName(method);
        if (method == RefractionMethod::kPaper) continue;
        // The analytic Jacobians against the autodiff ones, at the visible
        // points and at one on the normal through the camera centre.
        std::vector<Eigen::Vector3d> visible;
        for (int i = 0; i < kCount; ++i) {
          if (visibility[i] == Visibility::kOk) visible.push_back(points[i]);
        }
        visible.push_back(camera.center_in_world() - (camera.interface().normal.dot(camera.center_in_world()) -
                                                      camera.interface().inner_offset + 0.1) *
                                                         camera.interface().normal);
        std::vector<Eigen::Matrix<double, 2, 3>> jacobians(visible.size());
        camera.ProjectionJacobians(visible.data(), int(visible.size()), method, jacobians.data());
        double max_relative = 0.0;
        for (size_t i = 0; i < visible.size(); ++i) {
          const Eigen::Matrix<double, 2, 3> expected = camera.ProjectionJacobian(visible[i], method);
          max_relative = std::max(max_relative, (jacobians[i] - expected).norm() / expected.norm());
        }
        EXPECT_LE(max_relative, 1e-9) << RefractionMethodName(method);
      }
    }
  }
  for (Visibility status : {Visibility::kOk, Visibility::kNotInWater, Visibility::kBehindCamera,
                            Visibility::kOutsideAperture, Visibility::kOutsideImage}) {
    EXPECT_GT(seen[status], 100) << VisibilityName(status);
  }
  EXPECT_GT(seen_in_view[0], 100);
  EXPECT_GT(seen_in_view[1], 100);
}

TEST(RefractiveCamera, RejectsCameraInsideTheGlass) {
  const TestRig rig = MakeRig(CameraKind::kFrontWindow, 0.3, false);
  const Eigen::Quaterniond q = rig.camera.cam_from_world().rotation;
  EXPECT_THROW(RefractiveCamera(rig.camera.pinhole(), Rigid3d(q, -(q * Eigen::Vector3d(0.1, -0.002, 0.05))),
                                rig.camera.interface()),
               Error);
}

TEST(RefractiveCamera, ViewingDirectionObeysSnellsLaw) {
  const TestRig rig = MakeRig(CameraKind::kSideWindow, 0.2, false);
  const FlatInterface& face = rig.camera.interface();
  for (int trial = 0; trial < 1000; ++trial) {
    const Eigen::Vector3d point = RandomPoint(rig, 0.2);
    Eigen::Vector3d in_water, air;
    ASSERT_EQ(rig.camera.ViewingDirectionInWater(point, RefractionMethod::kExact, &in_water), Visibility::kOk);
    ASSERT_TRUE(rig.camera.AirRayDirection(point, RefractionMethod::kExact, &air));
    air.normalize();
    EXPECT_NEAR(in_water.norm(), 1.0, 1e-12);
    // n_air sin(air) = n_water sin(water), in the same plane, towards the camera.
    EXPECT_NEAR(face.n_air * air.cross(face.normal).norm(), face.n_water * in_water.cross(face.normal).norm(), 1e-12);
    EXPECT_GT(in_water.dot(face.normal), 0.0);
    EXPECT_NEAR(in_water.cross(face.normal).normalized().dot(air.cross(face.normal).normalized()), -1.0, 1e-9);
  }
}

}  // namespace
}  // namespace fishmocap
