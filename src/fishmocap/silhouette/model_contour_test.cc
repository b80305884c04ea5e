#include "fishmocap/silhouette/model_contour.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "fishmocap/model/species.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/testing/test_utils.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using testing::Uniform;

// A 1920×1080 replica of the reference set-up: a front camera through the front
// window and a top camera through the water surface (default tank), and a side
// camera through the left window.
Scene TestScene() {
  Scene scene;
  auto add = [&](const std::string& name, const Eigen::Matrix3d& cam_from_world_rotation,
                 const Eigen::Vector3d& center_in_world, ViewThrough view_through) {
    SceneCamera camera;
    camera.name = name;
    camera.pinhole = PinholeCamera(1920, 1080, 1400.0, 1400.0, 959.5, 539.5,
                                   {-0.05, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0});
    const Eigen::Quaterniond rotation(cam_from_world_rotation);
    camera.cam_from_world = Rigid3d(rotation, -(rotation * center_in_world));
    camera.view_through = view_through;
    scene.cameras.push_back(camera);
  };
  Eigen::Matrix3d front;  // rows: camera x, y, z axes in the world frame
  front << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  Eigen::Matrix3d top;
  top << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  Eigen::Matrix3d side;
  side << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  add("front", front, {0.13, -0.31, 0.085}, ViewThrough::kFront);
  add("top", top, {0.13, 0.09, 0.60}, ViewThrough::kWaterSurface);
  add("side", side, {-0.27, 0.09, 0.085}, ViewThrough::kLeft);
  return scene;
}

RigOptions ThreeBendValues() {
  RigOptions options;
  options.num_bend = 3;
  return options;
}

// A built-in species with a three-value bend rig, its extractor and the scene.
struct Fixture {
  explicit Fixture(const std::string& species) : model(MakeSpeciesModel(species)) {}
  FishModel model;
  FishRig rig{model, ThreeBendValues()};
  ContourExtractor extractor{model};
  Scene scene = TestScene();
};

const Fixture& TheFixture() {
  static const Fixture fixture("sailfin_molly_male");
  return fixture;
}

// Random poses per species and view in MatchesSupersampledMaskBoundary;
// FISHMOCAP_CONTOUR_POSES overrides it (e.g. 200 for the full measurement).
int NumPoses() {
  const char* value = std::getenv("FISHMOCAP_CONTOUR_POSES");
  return value ? std::max(1, std::atoi(value)) : 4;
}

// A random pose well inside the water: all yaw and pitch, bending within ±40°.
std::vector<double> RandomPose(const FishRig& rig) {
  std::vector<double> params(rig.layout().Size(), 0.0);
  params[PoseLayout::kX] = Uniform(0.06, 0.20);
  params[PoseLayout::kY] = Uniform(0.05, 0.13);
  params[PoseLayout::kZ] = Uniform(0.04, 0.11);
  params[PoseLayout::kYaw] = Uniform(-kPi, kPi);
  params[PoseLayout::kPitch] = Uniform(-0.5 * kPi, 0.5 * kPi);
  for (int k = 0; k < rig.layout().num_bend; ++k) params[PoseLayout::kBend + k] = Uniform(-0.7, 0.7);
  for (int i = 0; i < 3; ++i) params[rig.layout().ScaleIndex() + i] = 1.0;
  return params;
}

std::vector<Eigen::Vector3d> Skin(const FishRig& rig, const std::vector<double>& params) {
  std::vector<Affine34<double>> skinning(rig.num_joints());
  std::vector<Eigen::Vector3d> vertices(rig.num_vertices());
  rig.SkinningMatrices(params.data(), skinning.data());
  rig.SkinVertices(skinning.data(), vertices.data());
  return vertices;
}

// The independent reference: a 4× supersampled rasterisation of the projected
// triangles of the enabled groups. Each triangle is filled as the straight
// triangle of its exactly projected vertices (point-in-triangle test on the
// sub-pixel centres). Under refraction a straight 3-D edge projects to a
// slightly curved one; the triangles here are millimetres across, so the
// curve differs from the chord by far less than a sub-pixel.
class SupersampledMask {
 public:
  // `factor` sub-pixels per pixel along each axis; the raster covers the
  // projected vertices, or only [window_min, window_max] (pixels) when given.
  explicit SupersampledMask(int factor = 4) : factor_(factor) {}

  // False when a vertex has no pixel.
  bool Rasterise(const RefractiveCamera& camera, const FishModel& model,
                 const std::vector<Eigen::Vector3d>& vertices, RefractionMethod method,
                 const std::vector<std::string>& groups,
                 const Eigen::Vector2d& window_min = Eigen::Vector2d::Constant(-1e300),
                 const Eigen::Vector2d& window_max = Eigen::Vector2d::Constant(1e300)) {
    std::vector<Eigen::Vector2d> pixels(vertices.size());
    std::vector<Eigen::Vector3i> triangles;
    Eigen::Vector2d low(1e300, 1e300), high(-1e300, -1e300);
    for (const MeshGroup& group : model.groups) {
      const bool wanted = groups.empty() ? group.enabled
                                         : std::find(groups.begin(), groups.end(), group.name) != groups.end();
      if (!wanted) continue;
      for (const Eigen::Vector3i& triangle : group.triangles) {
        triangles.push_back(triangle);
        for (int k = 0; k < 3; ++k) {
          if (camera.Project(vertices[triangle[k]], method, &pixels[triangle[k]]) != Visibility::kOk) return false;
          low = low.cwiseMin(pixels[triangle[k]]);
          high = high.cwiseMax(pixels[triangle[k]]);
        }
      }
    }
    low = low.cwiseMax(window_min);
    high = high.cwiseMin(window_max);
    origin_ = low.array().floor() - 2.0;
    width_ = int((high.x() - origin_.x() + 2.0) * factor_);
    height_ = int((high.y() - origin_.y() + 2.0) * factor_);
    mask_.assign(size_t(width_) * height_, 0);
    for (const Eigen::Vector3i& triangle : triangles) {
      const Eigen::Vector2d p[3] = {pixels[triangle[0]], pixels[triangle[1]], pixels[triangle[2]]};
      const double area = (p[1] - p[0]).x() * (p[2] - p[0]).y() - (p[1] - p[0]).y() * (p[2] - p[0]).x();
      if (area == 0.0) continue;
      const Eigen::Vector2d box_low = p[0].cwiseMin(p[1]).cwiseMin(p[2]);
      const Eigen::Vector2d box_high = p[0].cwiseMax(p[1]).cwiseMax(p[2]);
      const int i0 = std::max(0, int(std::floor((box_low.x() - origin_.x()) * factor_)));
      const int i1 = std::min(width_ - 1, int(std::ceil((box_high.x() - origin_.x()) * factor_)));
      const int j0 = std::max(0, int(std::floor((box_low.y() - origin_.y()) * factor_)));
      const int j1 = std::min(height_ - 1, int(std::ceil((box_high.y() - origin_.y()) * factor_)));
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i) {
          const Eigen::Vector2d q = SubPixel(i, j);
          bool inside = true;
          for (int k = 0; k < 3 && inside; ++k) {
            const Eigen::Vector2d side = p[(k + 1) % 3] - p[k];
            const Eigen::Vector2d to_q = q - p[k];
            inside = area * (side.x() * to_q.y() - side.y() * to_q.x()) >= 0.0;
          }
          if (inside) mask_[size_t(j) * width_ + i] = 1;
        }
      }
    }
    // Boundary points: midpoints between 4-neighbouring sub-pixels that differ.
    boundary_.clear();
    for (int j = 0; j < height_; ++j) {
      for (int i = 0; i < width_; ++i) {
        if (i + 1 < width_ && At(i, j) != At(i + 1, j)) boundary_.push_back(0.5 * (SubPixel(i, j) + SubPixel(i + 1, j)));
        if (j + 1 < height_ && At(i, j) != At(i, j + 1)) boundary_.push_back(0.5 * (SubPixel(i, j) + SubPixel(i, j + 1)));
      }
    }
    return true;
  }

  const std::vector<Eigen::Vector2d>& boundary() const { return boundary_; }

  // Whether the sub-pixel nearest to `pixel` is set.
  bool Inside(const Eigen::Vector2d& pixel) const {
    const int i = int(std::floor((pixel.x() - origin_.x()) * factor_));
    const int j = int(std::floor((pixel.y() - origin_.y()) * factor_));
    return i >= 0 && j >= 0 && i < width_ && j < height_ && At(i, j);
  }

  double DistanceToBoundary(const Eigen::Vector2d& pixel) const {
    double best = 1e300;
    for (const Eigen::Vector2d& point : boundary_) best = std::min(best, (point - pixel).squaredNorm());
    return std::sqrt(best);
  }

 private:
  // Centre of sub-pixel (i, j), pixels.
  Eigen::Vector2d SubPixel(int i, int j) const {
    return origin_ + Eigen::Vector2d((i + 0.5) / factor_, (j + 0.5) / factor_);
  }
  char At(int i, int j) const { return mask_[size_t(j) * width_ + i]; }

  int factor_;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  int width_ = 0, height_ = 0;
  std::vector<char> mask_;
  std::vector<Eigen::Vector2d> boundary_;
};

// Distance from a sample to the mask boundary. The 4× raster misses fin tips,
// slivers and notch ends narrower than a sub-pixel, whose true boundary can lie
// up to a pixel or so from the raster's; beyond 0.25 px the distance is
// measured again on a 64× raster of a 4 px window around the sample.
// *inside: whether the sample lies in the mask at the resolution of the answer.
double SampleToBoundary(const SupersampledMask& mask, const RefractiveCamera& camera, const FishModel& model,
                        const std::vector<Eigen::Vector3d>& vertices, RefractionMethod method,
                        const std::vector<std::string>& groups, const Eigen::Vector2d& pixel, bool* inside,
                        int* refined) {
  const double coarse = mask.DistanceToBoundary(pixel);
  *inside = mask.Inside(pixel);
  if (coarse <= 0.25) return coarse;
  ++*refined;
  SupersampledMask fine(64);
  EXPECT_TRUE(fine.Rasterise(camera, model, vertices, method, groups, pixel.array() - 2.0, pixel.array() + 2.0));
  *inside = fine.Inside(pixel);
  return std::min(coarse, fine.DistanceToBoundary(pixel));
}

double DistanceToSegment(const Eigen::Vector2d& point, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double length_squared = ab.squaredNorm();
  const double s = length_squared > 0.0 ? std::clamp((point - a).dot(ab) / length_squared, 0.0, 1.0) : 0.0;
  return (a + s * ab - point).norm();
}

// Distance from a point to the contour polylines (their segments).
double DistanceToContour(const Eigen::Vector2d& point, const ModelContour& contour) {
  double best = 1e300;
  for (const ContourPolyline& polyline : contour.polylines) {
    for (int s = polyline.begin; s < polyline.end; ++s) {
      const int next = s + 1 < polyline.end ? s + 1 : (polyline.closed ? polyline.begin : s);
      best = std::min(best, DistanceToSegment(point, contour.samples[s].pixel, contour.samples[next].pixel));
    }
  }
  return best;
}

struct Accuracy {
  double sum = 0.0;
  double max = 0.0;
  int count = 0;
  void Add(double distance) {
    sum += distance;
    max = std::max(max, distance);
    ++count;
  }
  double Mean() const { return count ? sum / count : 0.0; }
};

TEST(ContourExtractor, Nominal) {
  const Fixture& fixture = TheFixture();
  const RefractiveCamera camera = fixture.scene.MakeRefractiveCamera(0);
  std::vector<double> params(fixture.rig.layout().Size(), 0.0);
  params[PoseLayout::kX] = 0.13;
  params[PoseLayout::kY] = 0.09;
  params[PoseLayout::kZ] = 0.085;
  for (int i = 0; i < 3; ++i) params[fixture.rig.layout().ScaleIndex() + i] = 1.0;
  ContourWorkspace workspace;
  ModelContour contour;
  fixture.extractor.ExtractPosed(fixture.rig, params, camera, ContourOptions(), &workspace, &contour);
  // A fish seen from the side: one closed outer contour around body and fins.
  ASSERT_FALSE(contour.samples.empty());
  EXPECT_GT(contour.num_sampled_edges, 0);
  int closed_samples = 0;
  for (const ContourPolyline& polyline : contour.polylines) {
    if (polyline.closed) closed_samples += polyline.end - polyline.begin;
  }
  EXPECT_GE(closed_samples, 0.95 * contour.samples.size());
  for (const ContourSample& sample : contour.samples) {
    EXPECT_LT(sample.vertex_a, sample.vertex_b);
    EXPECT_GE(sample.t, 0.0);
    EXPECT_LE(sample.t, 1.0);
    Eigen::Vector2d pixel;
    const std::vector<Eigen::Vector3d>& vertices = workspace.skinned_vertices();
    ASSERT_EQ(camera.Project((1.0 - sample.t) * vertices[sample.vertex_a] + sample.t * vertices[sample.vertex_b],
                             RefractionMethod::kExact, &pixel),
              Visibility::kOk);
    EXPECT_LT((pixel - sample.pixel).norm(), 1e-9);
  }
  EXPECT_TRUE(contour.jacobian.empty());
}

TEST(ContourOptions, Check) {
  ContourOptions options;
  EXPECT_NO_THROW(options.Check());
  options.max_spacing_px = 0.0;
  EXPECT_THROW(options.Check(), Error);
  options.max_spacing_px = 1.0;
  options.jacobian = true;
  options.refraction = RefractionMethod::kPaper;
  EXPECT_THROW(options.Check(), Error);
}

TEST(ContourExtractor, UnknownGroupThrows) {
  const Fixture& fixture = TheFixture();
  const RefractiveCamera camera = fixture.scene.MakeRefractiveCamera(0);
  ContourOptions options;
  options.groups = {"no_such_fin"};
  ContourWorkspace workspace;
  ModelContour contour;
  const std::vector<double> params = RandomPose(fixture.rig);
  EXPECT_THROW(fixture.extractor.ExtractPosed(fixture.rig, params, camera, options, &workspace, &contour), Error);
}

// Symmetric distance between the model contour and the boundary of the
// supersampled mask, refraction on and off, front, top and side cameras.
TEST(ContourExtractor, MatchesSupersampledMaskBoundary) {
  const int kPoses = NumPoses();
  ContourWorkspace workspace;
  ModelContour contour;
  for (const SpeciesInfo& species : BuiltInSpecies()) {
  const Fixture fixture(species.name);
  for (int camera_index = 0; camera_index < int(fixture.scene.cameras.size()); ++camera_index) {
    const RefractiveCamera camera = fixture.scene.MakeRefractiveCamera(camera_index);
    for (RefractionMethod method : {RefractionMethod::kExact, RefractionMethod::kNone}) {
      Accuracy to_mask, to_contour;
      int poses = 0;
      double max_spacing = 0.0, coarse_max = 0.0;
      int steps = 0, long_steps = 0, refined = 0, closed_samples = 0;
      for (int attempt = 0; poses < kPoses && attempt < 10 * kPoses; ++attempt) {
        const std::vector<double> params = RandomPose(fixture.rig);
        const std::vector<Eigen::Vector3d> vertices = Skin(fixture.rig, params);
        SupersampledMask mask;
        if (!mask.Rasterise(camera, fixture.model, vertices, method, {})) continue;
        ContourOptions options;
        options.refraction = method;
        fixture.extractor.Extract(camera, vertices, options, &workspace, &contour);
        ASSERT_FALSE(contour.samples.empty());
        ++poses;
        for (const ContourSample& sample : contour.samples) {
          coarse_max = std::max(coarse_max, mask.DistanceToBoundary(sample.pixel));
          bool inside = false;
          const double distance =
              SampleToBoundary(mask, camera, fixture.model, vertices, method, {}, sample.pixel, &inside, &refined);
          to_mask.Add(distance);
          // (b) Every sample is on the boundary, none deep inside the mask.
          EXPECT_LE(distance, 0.5) << "pose " << poses << " at " << sample.pixel.transpose()
                                   << (inside ? " inside" : " outside");
        }
        for (const Eigen::Vector2d& point : mask.boundary()) to_contour.Add(DistanceToContour(point, contour));
        for (const ContourPolyline& polyline : contour.polylines) {
          if (polyline.closed) closed_samples += polyline.end - polyline.begin;
          for (int s = polyline.begin + 1; s < polyline.end; ++s) {
            const double spacing = (contour.samples[s].pixel - contour.samples[s - 1].pixel).norm();
            max_spacing = std::max(max_spacing, spacing);
            ++steps;
            long_steps += spacing > 1.0 + 1e-9;
          }
        }
      }
      ASSERT_EQ(poses, kPoses);
      const double mean = (to_mask.sum + to_contour.sum) / (to_mask.count + to_contour.count);
      std::printf("%-26s %-5s %-5s %d poses: contour->mask mean %.4f max %.4f (4x raster alone: max %.4f, %d of %d "
                  "samples refined at 64x) | mask->contour mean %.4f max %.4f | symmetric mean %.4f | "
                  "steps > 1 px: %d of %d (longest %.3f px) | in closed polylines %.1f%%\n",
                  species.name.c_str(), fixture.scene.cameras[camera_index].name.c_str(),
                  RefractionMethodName(method), kPoses,
                  to_mask.Mean(), to_mask.max, coarse_max, refined, to_mask.count, to_contour.Mean(),
                  to_contour.max, mean, long_steps, steps, max_spacing, 100.0 * closed_samples / to_mask.count);
      EXPECT_LE(mean, 0.1);
      EXPECT_LE(to_mask.max, 0.5);
      EXPECT_LE(to_contour.max, 0.5);
      // Steps within an edge are at most 1 px; joins of free ends at most 2 px.
      EXPECT_LE(max_spacing, 2.0 + 1e-9);
      EXPECT_LE(long_steps, 0.01 * steps);
    }
  }
  }
}

// d pixel / d params against central differences with (a, b, t) held fixed.
TEST(ContourExtractor, JacobianMatchesCentralDifferences) {
  const Fixture& fixture = TheFixture();
  ContourWorkspace workspace;
  ModelContour contour;
  for (int camera_index = 0; camera_index < int(fixture.scene.cameras.size()); ++camera_index) {
    const RefractiveCamera camera = fixture.scene.MakeRefractiveCamera(camera_index);
    for (RefractionMethod method : {RefractionMethod::kExact, RefractionMethod::kNone}) {
      ContourOptions options;
      options.refraction = method;
      options.jacobian = true;
      std::vector<double> params = RandomPose(fixture.rig);
      params[PoseLayout::kRoll] = Uniform(-0.3, 0.3);
      for (int i = 0; i < 3; ++i) params[fixture.rig.layout().ScaleIndex() + i] = Uniform(0.9, 1.1);
      fixture.extractor.ExtractPosed(fixture.rig, params, camera, options, &workspace, &contour);
      ASSERT_FALSE(contour.samples.empty());
      const int num_params = int(params.size());
      ASSERT_EQ(contour.num_params, num_params);
      ASSERT_EQ(contour.jacobian.size(), contour.samples.size() * 2 * num_params);
      double worst = 0.0;
      for (size_t s = 0; s < contour.samples.size(); s += 7) {
        const ContourSample& sample = contour.samples[s];
        auto pixel_at = [&](const std::vector<double>& p) {
          const std::vector<Eigen::Vector3d> vertices = Skin(fixture.rig, p);
          Eigen::Vector2d pixel;
          EXPECT_EQ(camera.Project((1.0 - sample.t) * vertices[sample.vertex_a] + sample.t * vertices[sample.vertex_b],
                                   method, &pixel),
                    Visibility::kOk);
          return pixel;
        };
        const auto analytic = contour.SampleJacobian(int(s));
        for (int p = 0; p < num_params; ++p) {
          constexpr double kStep = 1e-6;
          std::vector<double> plus = params, minus = params;
          plus[p] += kStep;
          minus[p] -= kStep;
          const Eigen::Vector2d numeric = (pixel_at(plus) - pixel_at(minus)) / (2.0 * kStep);
          const double error = (analytic.col(p) - numeric).norm() / (1.0 + numeric.norm());
          worst = std::max(worst, error);
          EXPECT_LT(error, 1e-5) << "sample " << s << " param " << p << ": " << analytic.col(p).transpose()
                                 << " vs " << numeric.transpose();
        }
      }
      std::printf("%-5s %-5s worst relative Jacobian error %.2e\n",
                  fixture.scene.cameras[camera_index].name.c_str(), RefractionMethodName(method), worst);
      // Some columns only (a fit with roll and size held, one bend fixed):
      // those equal the full Jacobian's, checked above against central
      // differences; the others are 0.
      const std::vector<double> full = contour.jacobian;
      const PoseLayout& layout = fixture.rig.layout();
      options.jacobian_params = {PoseLayout::kX, PoseLayout::kY, PoseLayout::kZ, PoseLayout::kYaw,
                                 PoseLayout::kPitch, PoseLayout::kBend};
      for (int k = 2; k < layout.num_bend; ++k) options.jacobian_params.push_back(PoseLayout::kBend + k);
      fixture.extractor.ExtractPosed(fixture.rig, params, camera, options, &workspace, &contour);
      ASSERT_EQ(contour.jacobian.size(), full.size());
      for (size_t s = 0; s < contour.samples.size(); ++s) {
        for (int p = 0; p < num_params; ++p) {
          const bool active = std::count(options.jacobian_params.begin(), options.jacobian_params.end(), p) > 0;
          for (int row = 0; row < 2; ++row) {
            const size_t i = s * 2 * num_params + size_t(row * num_params + p);
            if (active) {
              EXPECT_NEAR(contour.jacobian[i], full[i], 1e-9 * (1.0 + std::abs(full[i]))) << "sample " << s << " param " << p;
            } else {
              EXPECT_EQ(contour.jacobian[i], 0.0) << "sample " << s << " param " << p;
            }
          }
        }
      }
      options.jacobian_params = {PoseLayout::kY, PoseLayout::kX};
      EXPECT_THROW(fixture.extractor.ExtractPosed(fixture.rig, params, camera, options, &workspace, &contour), Error);
    }
  }
}

// Silhouette edges by brute force: facing from ViewingDirectionInWater at every
// centroid, adjacency from a map.
std::set<std::pair<int, int>> BruteForceSilhouette(const RefractiveCamera& camera, const FishModel& model,
                                                    const std::vector<Eigen::Vector3d>& vertices,
                                                    RefractionMethod method) {
  std::set<std::pair<int, int>> result;
  for (const MeshGroup& group : model.groups) {
    if (!group.enabled) continue;
    std::map<std::pair<int, int>, std::vector<int>> faces_of_edge;
    std::vector<int> facing(group.triangles.size());
    for (size_t t = 0; t < group.triangles.size(); ++t) {
      const Eigen::Vector3i& tri = group.triangles[t];
      const Eigen::Vector3d& a = vertices[tri[0]];
      const Eigen::Vector3d& b = vertices[tri[1]];
      const Eigen::Vector3d& c = vertices[tri[2]];
      Eigen::Vector3d to_camera;
      EXPECT_EQ(camera.ViewingDirectionInWater((a + b + c) / 3.0, method, &to_camera), Visibility::kOk);
      facing[t] = (b - a).cross(c - a).dot(to_camera) >= 0.0;
      for (int k = 0; k < 3; ++k) {
        const int u = tri[k], v = tri[(k + 1) % 3];
        faces_of_edge[{std::min(u, v), std::max(u, v)}].push_back(int(t));
      }
    }
    for (const auto& [edge, faces] : faces_of_edge) {
      if (faces.size() == 1 || facing[faces[0]] != facing[faces[1]]) result.insert(edge);
    }
  }
  return result;
}

// (d) Near the front window the refracted viewing direction and the straight
// ray give different silhouette edges; each matches its brute-force set.
TEST(ContourExtractor, RefractedFacingDiffersFromStraight) {
  const Fixture& fixture = TheFixture();
  const RefractiveCamera camera = fixture.scene.MakeRefractiveCamera(0);
  std::vector<double> params(fixture.rig.layout().Size(), 0.0);
  // Close to the front glass and far to the side, seen obliquely.
  params[PoseLayout::kX] = 0.03;
  params[PoseLayout::kY] = 0.03;
  params[PoseLayout::kZ] = 0.03;
  params[PoseLayout::kYaw] = 0.4;
  for (int i = 0; i < 3; ++i) params[fixture.rig.layout().ScaleIndex() + i] = 1.0;
  const std::vector<Eigen::Vector3d> vertices = Skin(fixture.rig, params);
  ContourWorkspace workspace;
  std::set<std::pair<int, int>> sets[2];
  int index = 0;
  for (RefractionMethod method : {RefractionMethod::kExact, RefractionMethod::kNone}) {
    ContourOptions options;
    options.refraction = method;
    std::vector<std::array<int, 2>> edges;
    fixture.extractor.SilhouetteEdges(camera, vertices, options, &workspace, &edges);
    for (const std::array<int, 2>& edge : edges) sets[index].insert({edge[0], edge[1]});
    EXPECT_EQ(sets[index].size(), edges.size());
    EXPECT_EQ(sets[index], BruteForceSilhouette(camera, fixture.model, vertices, method));
    ++index;
  }
  std::vector<std::pair<int, int>> only_one;
  std::set_symmetric_difference(sets[0].begin(), sets[0].end(), sets[1].begin(), sets[1].end(),
                                std::back_inserter(only_one));
  std::printf("silhouette edges: refracted %zu, straight %zu, in only one %zu\n", sets[0].size(),
              sets[1].size(), only_one.size());
  EXPECT_GE(only_one.size(), 5u);
}

// An open, single-layer mesh: a wavy square sheet of one group, seen at random
// orientations through the front window. Its interior edges have one triangle
// on each side on screen, so only the rim and the folds bound its mask; every
// contour sample must lie on the boundary of the supersampled mask.
TEST(ContourExtractor, OpenSheetContourIsTheBoundaryOfItsMask) {
  const Scene scene = TestScene();
  const RefractiveCamera camera = scene.MakeRefractiveCamera(0);
  constexpr int kCells = 12;             // grid cells along each side
  constexpr double kSide = 0.02;         // metres
  FishModel model;
  model.joints.push_back(Joint{"root"});
  MeshGroup sheet;
  sheet.name = "sheet";
  for (int i = 0; i < kCells; ++i) {
    for (int j = 0; j < kCells; ++j) {
      const int a = i * (kCells + 1) + j, b = a + 1, c = a + kCells + 1, d = c + 1;
      sheet.triangles.push_back({a, c, d});
      sheet.triangles.push_back({a, d, b});
    }
  }
  model.groups.push_back(sheet);
  model.vertices.resize((kCells + 1) * (kCells + 1));
  const ContourExtractor extractor(model);
  ContourWorkspace workspace;
  ModelContour contour;
  double worst = 0.0;
  int refined = 0, extracted = 0;
  for (int trial = 0; trial < 500; ++trial) {
    const double amplitude = Uniform(0.002, 0.006);
    const Eigen::Vector3d axis = Eigen::Vector3d(Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1)).normalized();
    // Near edge-on (the sheet's normal, +z, is across the view), so that its waves fold over on screen.
    const Eigen::Matrix3d rotation = Eigen::AngleAxisd(Uniform(-0.4, 0.4), axis).toRotationMatrix();
    const Eigen::Vector3d centre(Uniform(0.06, 0.20), Uniform(0.03, 0.10), Uniform(0.04, 0.11));
    std::vector<Eigen::Vector3d> vertices;
    for (int i = 0; i <= kCells; ++i) {
      for (int j = 0; j <= kCells; ++j) {
        const double x = kSide * (double(i) / kCells - 0.5), y = kSide * (double(j) / kCells - 0.5);
        vertices.push_back(centre + rotation * Eigen::Vector3d(x, y, amplitude * std::sin(300 * x) * std::cos(200 * y)));
      }
    }
    SupersampledMask mask;
    if (!mask.Rasterise(camera, model, vertices, RefractionMethod::kExact, {})) continue;
    extractor.Extract(camera, vertices, ContourOptions(), &workspace, &contour);
    ++extracted;
    for (const ContourSample& sample : contour.samples) {
      bool inside = false;
      worst = std::max(worst, SampleToBoundary(mask, camera, model, vertices, RefractionMethod::kExact, {},
                                               sample.pixel, &inside, &refined));
    }
  }
  std::printf("open sheets: %d extracted, worst contour->mask %.4f px (%d samples refined)\n", extracted, worst,
              refined);
  EXPECT_GT(extracted, 400);
  EXPECT_LE(worst, 0.5);
}

// The per-group variant equals an extraction of each group alone.
TEST(ContourExtractor, PerGroupMatchesSingleGroups) {
  const Fixture& fixture = TheFixture();
  const RefractiveCamera camera = fixture.scene.MakeRefractiveCamera(1);
  std::vector<double> params = RandomPose(fixture.rig);
  params[PoseLayout::kPitch] = 0.2;
  const std::vector<Eigen::Vector3d> vertices = Skin(fixture.rig, params);
  ContourWorkspace workspace;
  std::vector<ModelContour> per_group;
  fixture.extractor.ExtractPerGroup(camera, vertices, ContourOptions(), &workspace, &per_group);
  std::vector<std::string> enabled;
  for (const MeshGroup& group : fixture.model.groups) {
    if (group.enabled) enabled.push_back(group.name);
  }
  ASSERT_EQ(per_group.size(), enabled.size());
  for (size_t g = 0; g < enabled.size(); ++g) {
    ContourOptions options;
    options.groups = {enabled[g]};
    ModelContour alone;
    fixture.extractor.Extract(camera, vertices, options, &workspace, &alone);
    ASSERT_EQ(alone.samples.size(), per_group[g].samples.size()) << enabled[g];
    for (size_t s = 0; s < alone.samples.size(); ++s) {
      EXPECT_EQ(alone.samples[s].pixel, per_group[g].samples[s].pixel);
    }
    // A group's own contour is the boundary of its own mask.
    SupersampledMask mask;
    ASSERT_TRUE(mask.Rasterise(camera, fixture.model, vertices, RefractionMethod::kExact, {enabled[g]}));
    int refined = 0;
    for (const ContourSample& sample : alone.samples) {
      bool inside = false;
      EXPECT_LE(SampleToBoundary(mask, camera, fixture.model, vertices, RefractionMethod::kExact, {enabled[g]},
                                 sample.pixel, &inside, &refined),
                0.5)
          << enabled[g];
    }
  }
}

// ContourOptions::separate_groups: the outer contour of the other groups,
// then each separate group's own contour (each checked against its mask in
// MatchesSupersampledMaskBoundary and PerGroupMatchesSingleGroups), with
// Jacobians that are those of the single extractions.
TEST(ContourExtractor, SeparateGroupsFollowTheOuterContourOfTheOthers) {
  const Fixture& fixture = TheFixture();
  const RefractiveCamera camera = fixture.scene.MakeRefractiveCamera(0);
  const std::vector<double> params = RandomPose(fixture.rig);
  std::vector<std::string> enabled;
  for (const MeshGroup& group : fixture.model.groups) {
    if (group.enabled) enabled.push_back(group.name);
  }
  ASSERT_GE(enabled.size(), 3u);
  const std::vector<std::string> separate = {enabled[2], enabled[1]};  // extracted in the model's order
  ContourOptions options;
  options.separate_groups = separate;
  options.jacobian = true;
  ContourWorkspace workspace;
  ModelContour combined;
  fixture.extractor.ExtractPosed(fixture.rig, params, camera, options, &workspace, &combined);

  std::vector<ModelContour> parts(3);
  ContourOptions part_options;
  part_options.jacobian = true;
  part_options.groups = enabled;
  part_options.groups.erase(part_options.groups.begin() + 1, part_options.groups.begin() + 3);
  fixture.extractor.ExtractPosed(fixture.rig, params, camera, part_options, &workspace, &parts[0]);
  for (int i = 1; i <= 2; ++i) {
    part_options.groups = {enabled[i]};
    fixture.extractor.ExtractPosed(fixture.rig, params, camera, part_options, &workspace, &parts[i]);
  }
  size_t next = 0, polylines = 0;
  int edges = 0, projected = 0;
  for (const ModelContour& part : parts) {
    ASSERT_FALSE(part.samples.empty());
    const int offset = int(next);
    for (size_t s = 0; s < part.samples.size(); ++s, ++next) {
      ASSERT_LT(next, combined.samples.size());
      EXPECT_EQ(combined.samples[next].pixel, part.samples[s].pixel);
      EXPECT_EQ(combined.SampleJacobian(int(next)), part.SampleJacobian(int(s)));
    }
    for (const ContourPolyline& line : part.polylines) {
      ASSERT_LT(polylines, combined.polylines.size());
      const ContourPolyline& combined_line = combined.polylines[polylines++];
      EXPECT_EQ(combined_line.begin, line.begin + offset);
      EXPECT_EQ(combined_line.end, line.end + offset);
      EXPECT_EQ(combined_line.closed, line.closed);
    }
    edges += part.num_sampled_edges;
    projected += part.num_projected_samples;
    EXPECT_EQ(part.num_outer_samples, int(part.samples.size()));
  }
  EXPECT_EQ(next, combined.samples.size());
  EXPECT_EQ(polylines, combined.polylines.size());
  EXPECT_EQ(edges, combined.num_sampled_edges);
  EXPECT_EQ(projected, combined.num_projected_samples);
  EXPECT_EQ(combined.num_outer_samples, int(parts[0].samples.size()));

  options.separate_groups = {"no_such_fin"};
  EXPECT_THROW(fixture.extractor.ExtractPosed(fixture.rig, params, camera, options, &workspace, &combined), Error);
}

}  // namespace
}  // namespace fishmocap
