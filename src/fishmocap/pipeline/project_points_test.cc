#include "fishmocap/pipeline/project_points.h"

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fishmocap/pipeline/demo.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using ::testing::HasSubstr;

// One output row: u, v (empty when not visible) and the status word.
struct Row {
  std::string u, v, status;
};

// Parses "u,v,status" output; fails the test on a malformed layout.
std::vector<Row> ParseOutput(const std::string& text) {
  std::istringstream stream(text);
  std::string line;
  std::vector<Row> rows;
  if (!std::getline(stream, line) || line != "u,v,status") {
    ADD_FAILURE() << "bad header: " << line;
    return rows;
  }
  while (std::getline(stream, line)) {
    const size_t first = line.find(',');
    const size_t second = first == std::string::npos ? first : line.find(',', first + 1);
    if (second == std::string::npos || line.find(',', second + 1) != std::string::npos) {
      ADD_FAILURE() << "bad row: " << line;
      continue;
    }
    rows.push_back({line.substr(0, first), line.substr(first + 1, second - first - 1), line.substr(second + 1)});
  }
  return rows;
}

std::string PointsCsv(const std::vector<Eigen::Vector3d>& points) {
  std::ostringstream csv;
  csv.precision(17);
  csv << "x,y,z\n";
  for (const Eigen::Vector3d& point : points) csv << point.x() << "," << point.y() << "," << point.z() << "\n";
  return csv.str();
}

std::vector<Row> Project(const RefractiveCamera& camera, const std::string& csv,
                         RefractionMethod method = RefractionMethod::kExact, ProjectPointsSummary* summary = nullptr) {
  std::istringstream input(csv);
  std::ostringstream output;
  const ProjectPointsSummary result = ProjectPointsCsv(camera, method, input, "points.csv", output);
  if (summary) *summary = result;
  return ParseOutput(output.str());
}

// The message of the error ProjectPointsCsv throws, and checks nothing was written.
std::string ErrorOf(const std::string& csv) {
  const RefractiveCamera camera = DefaultScene().MakeRefractiveCamera(0);
  std::istringstream input(csv);
  std::ostringstream output;
  try {
    ProjectPointsCsv(camera, RefractionMethod::kExact, input, "points.csv", output);
  } catch (const Error& error) {
    EXPECT_EQ(output.str(), "") << "output written before the error";
    return error.what();
  }
  ADD_FAILURE() << "no error for:\n" << csv;
  return "";
}

// A camera at `center` (world frame) looking along `forward`, image x along
// forward × z, through the given face of the default tank.
RefractiveCamera LookingCamera(const Eigen::Vector3d& center, const Eigen::Vector3d& forward, ViewThrough view_through,
                               double focal = 1400.0, const Eigen::Vector3d& right_hint = Eigen::Vector3d::Zero()) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x =
      right_hint.isZero() ? z.cross(Eigen::Vector3d::UnitZ()).normalized() : right_hint.normalized();
  Eigen::Matrix3d rotation;
  rotation.row(0) = x.transpose();
  rotation.row(1) = z.cross(x).transpose();
  rotation.row(2) = z.transpose();
  const Eigen::Quaterniond cam_from_world_rotation(rotation);
  const Rigid3d cam_from_world(cam_from_world_rotation, -(cam_from_world_rotation * center));
  return RefractiveCamera(PinholeCamera(1920, 1080, focal, focal, 959.5, 539.5), cam_from_world,
                          MakeInterface(Tank(), view_through));
}

// Snell's law in vector form: `direction` (unit) crosses a face whose unit
// `normal` points back towards where the ray comes from.
Eigen::Vector3d Refract(const Eigen::Vector3d& direction, const Eigen::Vector3d& normal, double n_from, double n_to) {
  const double eta = n_from / n_to;
  const double cos_in = -normal.dot(direction);
  const double cos_out = std::sqrt(1.0 - eta * eta * (1.0 - cos_in * cos_in));
  return eta * direction + (eta * cos_in - cos_out) * normal;
}

// Distance (metres) from `point` to the light path that leaves the camera
// centre through `pixel` (an undistorted camera) and is refracted by the
// glass and the water: an independent forward trace of Snell's law.
double TracedMiss(const RefractiveCamera& camera, const Eigen::Vector2d& pixel, const Eigen::Vector3d& point) {
  const PinholeCamera& pinhole = camera.pinhole();
  const Eigen::Vector3d in_cam((pixel.x() - pinhole.cx()) / pinhole.fx(), (pixel.y() - pinhole.cy()) / pinhole.fy(),
                               1.0);
  const Eigen::Matrix3d rotation = camera.cam_from_world().rotation.toRotationMatrix();
  Eigen::Vector3d direction = (rotation.transpose() * in_cam).normalized();
  const FlatInterface& face = camera.interface();
  Eigen::Vector3d position = camera.center_in_world();
  // To the outer face, through the glass to the inner face, into the water.
  const double outer = face.inner_offset + face.glass_thickness;
  position += ((outer - face.normal.dot(position)) / face.normal.dot(direction)) * direction;
  direction = Refract(direction, face.normal, face.n_air, face.n_glass);
  position += ((face.inner_offset - face.normal.dot(position)) / face.normal.dot(direction)) * direction;
  direction = Refract(direction, face.normal, face.n_glass, face.n_water);
  const Eigen::Vector3d to_point = point - position;
  return (to_point - to_point.dot(direction) * direction).norm();
}

Eigen::Vector3d RandomPointInWater(const Tank& tank) {
  const Eigen::AlignedBox3d water = tank.WaterVolume();
  return Eigen::Vector3d(testing::Uniform(water.min().x(), water.max().x()),
                         testing::Uniform(water.min().y(), water.max().y()),
                         testing::Uniform(water.min().z(), water.max().z()));
}

TEST(ProjectPointsCsv, Nominal) {
  const RefractiveCamera camera = DefaultScene().MakeRefractiveCamera(0);  // front
  // On the optical axis, which is normal to the window: the principal point.
  const std::vector<Eigen::Vector3d> points = {{0.13, 0.09, 0.075}, {0.05, 0.02, 0.01}, {0.25, 0.17, 0.14}};
  ProjectPointsSummary summary;
  const std::vector<Row> rows = Project(camera, PointsCsv(points), RefractionMethod::kExact, &summary);
  EXPECT_EQ(summary.num_points, 3);
  EXPECT_EQ(summary.num_visible, 3);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_NEAR(std::stod(rows[0].u), 959.5, 1e-9);
  EXPECT_NEAR(std::stod(rows[0].v), 539.5, 1e-9);
  for (size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector2d pixel;
    ASSERT_EQ(camera.Project(points[i], RefractionMethod::kExact, &pixel), Visibility::kOk);
    EXPECT_EQ(rows[i].status, "ok");
    EXPECT_NEAR(std::stod(rows[i].u), pixel.x(), 1e-8);
    EXPECT_NEAR(std::stod(rows[i].v), pixel.y(), 1e-8);
  }
  // Lower left in the water is lower left in the image (v grows downwards).
  EXPECT_LT(std::stod(rows[1].u), 959.5);
  EXPECT_GT(std::stod(rows[1].v), 539.5);
}

TEST(ProjectPointsCsv, PixelsSeeThePointThroughGlassAndWater) {
  const Tank tank;
  const std::vector<RefractiveCamera> cameras = {
      LookingCamera({0.13, -0.31, 0.085}, Eigen::Vector3d::UnitY(), ViewThrough::kFront),
      LookingCamera({0.13, 0.09, 0.60}, -Eigen::Vector3d::UnitZ(), ViewThrough::kWaterSurface, 1400.0,
                    Eigen::Vector3d::UnitX()),
      LookingCamera({0.55, 0.02, 0.12}, Eigen::Vector3d(-1.0, 0.25, -0.15), ViewThrough::kRight, 900.0),
  };
  for (const RefractiveCamera& camera : cameras) {
    std::vector<Eigen::Vector3d> points;
    for (int i = 0; i < 200; ++i) points.push_back(RandomPointInWater(tank));
    const std::vector<Row> rows = Project(camera, PointsCsv(points));
    ASSERT_EQ(rows.size(), points.size());
    int visible = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      if (rows[i].status != "ok") continue;
      ++visible;
      const Eigen::Vector2d pixel(std::stod(rows[i].u), std::stod(rows[i].v));
      EXPECT_LT(TracedMiss(camera, pixel, points[i]), 1e-8) << points[i].transpose();
    }
    EXPECT_GT(visible, 100);
  }
}

TEST(ProjectPointsCsv, RefractionNoneIsTheStraightPinhole) {
  const RefractiveCamera camera = LookingCamera({0.10, -0.30, 0.10}, Eigen::Vector3d(0.1, 1.0, -0.1), ViewThrough::kFront);
  const std::vector<Eigen::Vector3d> points = {{0.13, 0.09, 0.085}, {0.02, 0.15, 0.12}};
  const std::vector<Row> none = Project(camera, PointsCsv(points), RefractionMethod::kNone);
  const std::vector<Row> exact = Project(camera, PointsCsv(points), RefractionMethod::kExact);
  ASSERT_EQ(none.size(), 2u);
  const Eigen::Matrix3d rotation = camera.cam_from_world().rotation.toRotationMatrix();
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d in_cam = rotation * (points[i] - camera.center_in_world());
    EXPECT_NEAR(std::stod(none[i].u), 1400.0 * in_cam.x() / in_cam.z() + 959.5, 1e-8);
    EXPECT_NEAR(std::stod(none[i].v), 1400.0 * in_cam.y() / in_cam.z() + 539.5, 1e-8);
    // Refraction moves the image by many pixels.
    EXPECT_GT(std::hypot(std::stod(none[i].u) - std::stod(exact[i].u), std::stod(none[i].v) - std::stod(exact[i].v)),
              5.0);
  }
}

TEST(ProjectPointsCsv, WritesOneRowPerInputRowWithAStatusWord) {
  const RefractiveCamera camera = DefaultScene().MakeRefractiveCamera(0);
  const std::string csv =
      "x,y,z\n"
      "0.13,0.09,0.085\n"
      "0.13,0.09,0.16\n"  // above the water level, below the wall top
      "\n"                // blank lines are skipped
      "-0.001,0.09,0.085\n"
      "0.13,0.181,0.085\n"
      "0.13,-0.1,0.085\n"  // in front of the window, in air
      "0.20,0.10,0.05\n";
  ProjectPointsSummary summary;
  const std::vector<Row> rows = Project(camera, csv, RefractionMethod::kExact, &summary);
  ASSERT_EQ(rows.size(), 6u);
  EXPECT_EQ(summary.num_points, 6);
  EXPECT_EQ(summary.num_visible, 2);
  const std::vector<std::string> expected = {"ok", "not_in_water", "not_in_water", "not_in_water", "not_in_water", "ok"};
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].status, expected[i]) << "row " << i;
    EXPECT_EQ(rows[i].u.empty(), expected[i] != "ok") << "row " << i;
    EXPECT_EQ(rows[i].v.empty(), expected[i] != "ok") << "row " << i;
  }
}

// The status word of one point, and that its u and v are empty.
std::string StatusOf(const RefractiveCamera& camera, const Eigen::Vector3d& point) {
  const std::vector<Row> rows = Project(camera, PointsCsv({point}));
  if (rows.size() != 1) return "(no row)";
  EXPECT_EQ(rows[0].u, "");
  EXPECT_EQ(rows[0].v, "");
  return rows[0].status;
}

TEST(ProjectPointsCsv, NamesWhyAPointIsNotVisible) {
  // In front of the window, looking along +x: points at smaller x are behind it.
  const RefractiveCamera sideways = LookingCamera({0.13, -0.05, 0.085}, Eigen::Vector3d::UnitX(), ViewThrough::kFront);
  EXPECT_EQ(StatusOf(sideways, {0.05, 0.09, 0.085}), "behind_camera");
  // Far left of the tank, looking obliquely at a point near the left wall: the
  // path reaches the front window's plane left of the pane (it would cross the
  // left wall instead).
  const RefractiveCamera oblique =
      LookingCamera({-0.2, -0.05, 0.085}, Eigen::Vector3d(0.87, 0.5, 0.0), ViewThrough::kFront, 300.0);
  EXPECT_EQ(StatusOf(oblique, {0.01, 0.15, 0.085}), "outside_aperture");
  // A narrow field of view: a corner of the water is off the image.
  const RefractiveCamera narrow = LookingCamera({0.13, -0.31, 0.085}, Eigen::Vector3d::UnitY(), ViewThrough::kFront, 20000.0);
  EXPECT_EQ(StatusOf(narrow, {0.01, 0.01, 0.01}), "outside_image");
  // ... while the centre of the tank, on its optical axis, is seen.
  EXPECT_EQ(Project(narrow, PointsCsv({{0.13, 0.09, 0.085}})).at(0).status, "ok");
}

TEST(ProjectPointsCsv, ChecksTheHeader) {
  for (const std::string csv : {"", "x,y\n0,0\n", "a,b,c\n0.1,0.1,0.1\n", "X,Y,Z\n", "0.1,0.1,0.1\n", "x,y,z,w\n"}) {
    EXPECT_THAT(ErrorOf(csv), HasSubstr("points.csv:1: expected the header 'x,y,z'")) << csv;
  }
  // Spaces around the names and Windows line ends are accepted.
  const RefractiveCamera camera = DefaultScene().MakeRefractiveCamera(0);
  EXPECT_EQ(Project(camera, " x , y , z \r\n0.13,0.09,0.085\r\n").size(), 1u);
}

TEST(ProjectPointsCsv, BadRowsNameTheLineAndColumn) {
  const std::string header_and_good_row = "x,y,z\n0.1,0.1,0.1\n";
  EXPECT_THAT(ErrorOf(header_and_good_row + "0.1,abc,0.1\n"), HasSubstr("points.csv:3: column y: 'abc'"));
  EXPECT_THAT(ErrorOf(header_and_good_row + "0.1,0.1,\n"), HasSubstr("points.csv:3: column z: ''"));
  EXPECT_THAT(ErrorOf(header_and_good_row + "1e999,0.1,0.1\n"), HasSubstr("points.csv:3: column x: '1e999'"));
  EXPECT_THAT(ErrorOf(header_and_good_row + "nan,0.1,0.1\n"), HasSubstr("points.csv:3: column x: 'nan'"));
  EXPECT_THAT(ErrorOf(header_and_good_row + "0.1 0.1,0.1,0.1\n"), HasSubstr("points.csv:3: column x:"));
  EXPECT_THAT(ErrorOf(header_and_good_row + "0.1,0.1\n"), HasSubstr("points.csv:3: expected 3 values x,y,z, found 2"));
  EXPECT_THAT(ErrorOf(header_and_good_row + "0.1,0.1,0.1,0.1\n"),
              HasSubstr("points.csv:3: expected 3 values x,y,z, found 4"));
  // Blank lines count towards the line number.
  EXPECT_THAT(ErrorOf(header_and_good_row + "\n\n0.1;0.1;0.1\n"), HasSubstr("points.csv:5: "));
  // The first bad row is reported even after many good ones.
  std::string long_csv = "x,y,z\n";
  for (int i = 0; i < 1000; ++i) long_csv += "0.1,0.1,0.1\n";
  EXPECT_THAT(ErrorOf(long_csv + "0.1,0.1,x\n0.1,y,0.1\n"), HasSubstr("points.csv:1002: column z: 'x'"));
}

}  // namespace
}  // namespace fishmocap
