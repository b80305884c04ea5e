// Mirror-image rejection against the synth ray tracer: pixels whose backward
// ray reaches the fish directly form the fish's blob, pixels whose ray reaches
// it after a total internal reflection form its mirror image. The association
// must keep the first and reject the second, with two views and with one.
#include "fishmocap/imaging/blob_association.h"

#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include "fishmocap/model/species.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/mask_renderer.h"
#include "fishmocap/util/angles.h"

namespace fishmocap {
namespace {

struct TracedView {
  RefractiveCamera camera;
  std::vector<ObservedBlob> blobs;
  int direct_blob = -1;  // index of the blob of direct hits
  int mirror_blob = -1;  // index of the blob of mirrored hits, if any
};

// The largest blob of a mask, or none.
std::optional<ObservedBlob> BlobOf(const std::vector<uint8_t>& mask, int width, int height) {
  const std::vector<ObservedBlob> blobs = ExtractObservedContours(mask.data(), width, height);
  if (blobs.empty()) return std::nullopt;
  return blobs.front();
}

TracedView Trace(const Scene& scene, int camera_index, const MeshIntersector& intersector) {
  const SceneCamera& camera = scene.cameras[camera_index];
  const int width = camera.pinhole.width(), height = camera.pinhole.height();
  const TankMedia media(scene.tank);
  std::vector<uint8_t> direct(width * height, 0), mirrored(width * height, 0);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const PixelTrace trace = TracePixel(media, camera, intersector, Eigen::Vector2d(u, v));
      if (trace.mesh < 0) continue;
      (trace.num_total_reflections == 0 ? direct : mirrored)[v * width + u] = 255;
    }
  }
  TracedView view{scene.MakeRefractiveCamera(camera_index), {}, -1, -1};
  if (auto blob = BlobOf(direct, width, height)) {
    view.direct_blob = static_cast<int>(view.blobs.size());
    view.blobs.push_back(*blob);
  }
  if (auto blob = BlobOf(mirrored, width, height)) {
    view.mirror_blob = static_cast<int>(view.blobs.size());
    view.blobs.push_back(*blob);
  }
  return view;
}

class MirrorImages : public ::testing::TestWithParam<double> {};

// The preset's fish at `position` and `yaw`, ray-traced in the front and top
// views.
struct TracedFish {
  DatasetPreset preset;
  Scene scene;
  FishPose pose;
  TracedView front, top;
};

TracedFish TraceFish(const Eigen::Vector3d& position, double yaw) {
  const DatasetPreset& preset = FindDatasetPreset("paper-dataset-1-small");
  const Scene scene = PresetScene(preset);
  const FishModel model = PresetFishModel(preset);
  const FishRig rig(model);
  FishPose pose;
  pose.root_position = position;
  pose.yaw = yaw;
  pose.bend = {0.0};
  TriangleMesh mesh;
  rig.PoseVertices(pose, &mesh.vertices);
  for (const MeshGroup& group : model.groups) {
    mesh.triangles.insert(mesh.triangles.end(), group.triangles.begin(), group.triangles.end());
  }
  MeshIntersector intersector;
  intersector.SetMeshes({mesh});
  return {preset, scene, pose, Trace(scene, scene.CameraIndex("front"), intersector),
          Trace(scene, scene.CameraIndex("top"), intersector)};
}

TEST_P(MirrorImages, AreRejectedWithTwoViewsAndWithOne) {
  // The fish just below the surface, near the front window, turned by the
  // parameter: the front camera looks up at the surface and sees it mirrored.
  const Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1-small"));
  const TracedFish traced = TraceFish(Eigen::Vector3d(0.13, 0.05, scene.tank.water_level - 0.012), GetParam());
  const DatasetPreset& preset = traced.preset;
  const FishPose& pose = traced.pose;
  const TracedView& front = traced.front;
  const TracedView& top = traced.top;
  ASSERT_GE(front.direct_blob, 0);
  ASSERT_GE(front.mirror_blob, 0) << "the set-up must show a mirror image";
  ASSERT_GE(top.direct_blob, 0);

  AssociationOptions options;
  options.fish_length = preset.fish_length;
  // Mirror blob first, so that neither order nor index decides.
  std::vector<ObservedBlob> front_blobs = {front.blobs[front.mirror_blob], front.blobs[front.direct_blob]};
  const BlobAssociation both = AssociateBlobs({{&front.camera, &front_blobs}, {&top.camera, &top.blobs}}, scene.tank, options);
  ASSERT_EQ(both.fish.size(), 1u);
  EXPECT_EQ(both.fish[0].num_views, 2);
  EXPECT_EQ(both.fish[0].blob_of_view[0], 1);  // the direct blob
  EXPECT_EQ(both.fish[0].blob_of_view[1], top.direct_blob);
  EXPECT_LT((both.fish[0].position - pose.root_position).norm(), 0.5 * preset.fish_length);
  EXPECT_EQ(both.role[0][0], BlobRole::kMirrorImage);

  const BlobAssociation single = AssociateBlobs({{&front.camera, &front_blobs}}, scene.tank, options);
  ASSERT_EQ(single.fish.size(), 1u);
  EXPECT_EQ(single.fish[0].blob_of_view[0], 1);
  EXPECT_EQ(single.role[0][0], BlobRole::kMirrorImage);
}

// A blob that a track explains as a fish (its predicted root projects into
// the blob's box) is never a mirror image, even where a kept blob appears
// mirrored: the mirror blob of MirrorImages, with a track predicting a fish
// at its centre, is a fish.
TEST(AssociateBlobs, ABlobATrackExplainsIsNoMirrorImage) {
  const Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1-small"));
  const TracedFish traced = TraceFish(Eigen::Vector3d(0.13, 0.05, scene.tank.water_level - 0.012), 0.0);
  const TracedView& front = traced.front;
  ASSERT_GE(front.direct_blob, 0);
  ASSERT_GE(front.mirror_blob, 0);
  AssociationOptions options;
  options.fish_length = traced.preset.fish_length;
  options.max_fish = 2;
  std::vector<ObservedBlob> blobs = {front.blobs[front.direct_blob], front.blobs[front.mirror_blob]};
  BlobView view{&front.camera, &blobs};
  EXPECT_EQ(AssociateBlobs({view}, scene.tank, options).role[0][1], BlobRole::kMirrorImage);
  const ObservedBlob& mirror = blobs[1];
  view.tracked_pixels = {Eigen::Vector2d(0.5 * (mirror.min_u + mirror.max_u), 0.5 * (mirror.min_v + mirror.max_v))};
  const BlobAssociation tracked = AssociateBlobs({view}, scene.tank, options);
  EXPECT_EQ(tracked.role[0][1], BlobRole::kFish);
  EXPECT_EQ(tracked.role[0][0], BlobRole::kFish);
}

INSTANTIATE_TEST_SUITE_P(Yaws, MirrorImages, ::testing::Values(0.0, 0.8, -0.8));

// Which faces mirror the water for a camera, against the ray tracer: the
// top camera (above the open surface) sees the fish lying on the bottom and
// the fish just below the surface in the middle without any mirror image,
// and MirrorFaces gives it neither the surface nor the bottom; the front
// camera (through the front window) sees the fish below the surface mirrored
// (MirrorImages above), and MirrorFaces gives it the surface and the bottom
// but neither the window it looks through nor the back window straight ahead.
TEST(MirrorFaces, OnlyFacesThatTheCameraSeesBeyondTheCriticalAngle) {
  const Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1-small"));
  const Tank& tank = scene.tank;
  const double middle_x = 0.5 * tank.inner_size.x(), middle_y = 0.5 * tank.inner_size.y();
  for (const double z : {0.008, tank.water_level - 0.012}) {
    const TracedFish traced = TraceFish(Eigen::Vector3d(middle_x, middle_y, z), 0.4);
    ASSERT_GE(traced.top.direct_blob, 0);
    EXPECT_LT(traced.top.mirror_blob, 0) << "the tracer shows a mirror image in the top view at z = " << z;
  }
  auto has = [](const std::vector<Plane3d>& planes, const Eigen::Vector3d& normal) {
    return std::any_of(planes.begin(), planes.end(), [&](const Plane3d& p) { return p.normal.isApprox(normal); });
  };
  const std::vector<Plane3d> top = MirrorFaces(tank, scene.MakeRefractiveCamera(scene.CameraIndex("top")));
  EXPECT_FALSE(has(top, Eigen::Vector3d::UnitZ()));
  EXPECT_FALSE(has(top, -Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(has(top, Eigen::Vector3d::UnitX()));  // its rays near the image's edges graze the side walls
  const std::vector<Plane3d> front = MirrorFaces(tank, scene.MakeRefractiveCamera(scene.CameraIndex("front")));
  EXPECT_TRUE(has(front, Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(has(front, -Eigen::Vector3d::UnitZ()));
  EXPECT_FALSE(has(front, -Eigen::Vector3d::UnitY()));
  EXPECT_FALSE(has(front, Eigen::Vector3d::UnitY()));
}

class FrontWallMirrorImages : public ::testing::TestWithParam<double> {};

TEST_P(FrontWallMirrorImages, TheRaysDecideWhateverTheAreas) {
  // The fish 8 mm behind the front window, low in the tank: the top camera
  // sees it mirrored in the window, where the mirror image can be the larger
  // blob; its ray continued straight meets the front camera's ray outside
  // the water.
  const TracedFish traced = TraceFish(Eigen::Vector3d(0.16, 0.008, 0.037), GetParam());
  ASSERT_GE(traced.front.direct_blob, 0);
  ASSERT_GE(traced.top.direct_blob, 0);
  ASSERT_GE(traced.top.mirror_blob, 0) << "the set-up must show a mirror image in the top view";
  std::printf("[ figures ] yaw %.2f rad: top view direct blob %d px, mirror image %d px\n", GetParam(),
              traced.top.blobs[traced.top.direct_blob].area, traced.top.blobs[traced.top.mirror_blob].area);
  AssociationOptions options;
  options.fish_length = traced.preset.fish_length;
  const std::vector<ObservedBlob> front_blobs = {traced.front.blobs[traced.front.direct_blob]};
  const BlobAssociation both =
      AssociateBlobs({{&traced.front.camera, &front_blobs}, {&traced.top.camera, &traced.top.blobs}}, traced.scene.tank,
                     options);
  ASSERT_EQ(both.fish.size(), 1u);
  EXPECT_EQ(both.fish[0].num_views, 2);
  EXPECT_EQ(both.fish[0].blob_of_view[1], traced.top.direct_blob);
  EXPECT_NE(both.role[1][traced.top.mirror_blob], BlobRole::kFish);
}

INSTANTIATE_TEST_SUITE_P(Yaws, FrontWallMirrorImages, ::testing::Values(-2.8, 0.3));

class WallMirrorImagesInBothViews : public ::testing::TestWithParam<double> {};

TEST_P(WallMirrorImagesInBothViews, AreNeitherTheFishNorASecondFish) {
  // The fish 8 mm from the right wall, heading along it (the parameter is its
  // yaw): both cameras see it mirrored in the wall. The front camera sees it
  // nearly end-on and its mirror image from the side, the larger blob (at
  // yaw 1.32 rad); the rays of the mirror image and of the fish's top blob
  // meet in the water, 11 mm apart. And the two mirror images' rays meet just
  // beyond the wall, within the margin that the association allows. With
  // room for several fish, the fish must be the direct blobs, and the mirror
  // images neither part of it nor a second fish.
  const TracedFish traced = TraceFish(Eigen::Vector3d(0.252, 0.06, 0.07), GetParam());
  ASSERT_GE(traced.front.direct_blob, 0);
  ASSERT_GE(traced.top.direct_blob, 0);
  ASSERT_GE(traced.front.mirror_blob, 0) << "the set-up must show a mirror image in the front view";
  ASSERT_GE(traced.top.mirror_blob, 0) << "the set-up must show a mirror image in the top view";
  std::printf("[ figures ] yaw %.2f rad: front view direct blob %d px, mirror image %d px\n", GetParam(),
              traced.front.blobs[traced.front.direct_blob].area, traced.front.blobs[traced.front.mirror_blob].area);
  AssociationOptions options;
  options.fish_length = traced.preset.fish_length;
  options.max_fish = 4;
  const BlobAssociation result =
      AssociateBlobs({{&traced.front.camera, &traced.front.blobs}, {&traced.top.camera, &traced.top.blobs}},
                     traced.scene.tank, options);
  ASSERT_EQ(result.fish.size(), 1u);
  EXPECT_EQ(result.fish[0].blob_of_view[0], traced.front.direct_blob);
  EXPECT_EQ(result.fish[0].blob_of_view[1], traced.top.direct_blob);
  EXPECT_EQ(result.role[0][traced.front.mirror_blob], BlobRole::kMirrorImage);
  EXPECT_EQ(result.role[1][traced.top.mirror_blob], BlobRole::kMirrorImage);
}

INSTANTIATE_TEST_SUITE_P(Yaws, WallMirrorImagesInBothViews, ::testing::Values(kPi / 2, 1.32));

// A square blob of side `size` pixels centred at `center`.
ObservedBlob SquareBlob(const Eigen::Vector2d& center, int size) {
  ObservedBlob blob;
  const int half = size / 2;
  blob.min_u = int(center.x()) - half;
  blob.max_u = int(center.x()) + half;
  blob.min_v = int(center.y()) - half;
  blob.max_v = int(center.y()) + half;
  for (int k = -half; k <= half; ++k) {
    blob.points.push_back(center + Eigen::Vector2d(k, -half));
    blob.points.push_back(center + Eigen::Vector2d(k, half));
    blob.points.push_back(center + Eigen::Vector2d(-half, k));
    blob.points.push_back(center + Eigen::Vector2d(half, k));
  }
  blob.area = size * size;
  return blob;
}

// A camera 1 m above a 40 × 30 cm tank sees beyond its walls, where no ray
// reaches the water. A blob there (noise at the image's edge), larger than
// every fish, takes no fish's place among the blobs that are associated.
TEST(AssociateBlobs, ABlobThatSeesNoWaterTakesNoFishsPlace) {
  Tank tank;
  tank.inner_size = Eigen::Vector3d(0.4, 0.3, 0.1);
  tank.water_level = 0.05;
  const Eigen::Matrix3d down = (Eigen::Matrix3d() << 1, 0, 0, 0, -1, 0, 0, 0, -1).finished();
  const RefractiveCamera camera(PinholeCamera(640, 480, 500, 500, 319.5, 239.5),
                                Rigid3d(Eigen::Quaterniond(down), -(down * Eigen::Vector3d(0.2, 0.15, 1.0))),
                                MakeInterface(tank, ViewThrough::kWaterSurface));
  std::vector<ObservedBlob> blobs = {SquareBlob({20, 20}, 15)};  // beyond the tank
  Ray3d ray;
  ASSERT_NE(camera.BackProject(ContourCentroid(blobs[0]), RefractionMethod::kExact, &ray), Visibility::kOk);
  for (int k = 0; k < 9; ++k) blobs.push_back(SquareBlob(Eigen::Vector2d(250 + 15 * (k % 3), 200 + 15 * (k / 3)), 9));
  AssociationOptions options;
  options.fish_length = 0.02;
  options.max_fish = 9;
  const BlobAssociation result = AssociateBlobs({{&camera, &blobs, true, {}}}, tank, options);
  EXPECT_EQ(result.fish.size(), 9u);
  EXPECT_EQ(result.role[0][0], BlobRole::kUnexplained);
  for (int b = 1; b < 10; ++b) EXPECT_EQ(result.role[0][b], BlobRole::kFish) << b;
}

TEST(AssociateBlobs, ABlobFarFromWhereTheFishAppearsMirroredIsNoMirrorImage) {
  // The fish's front blob, and a copy of it moved diagonally by three of its
  // box sizes: no mirror plane puts it there (the fish is in the middle of
  // the tank), so in one view with room for two fish it is a second fish.
  // Boxes that do not overlap have an intersection of negative sizes whose
  // product, the "volume", is positive: it must not count as overlap.
  const TracedFish traced = TraceFish(Eigen::Vector3d(0.13, 0.09, 0.075), 0.3);
  ASSERT_GE(traced.front.direct_blob, 0);
  const ObservedBlob& fish = traced.front.blobs[traced.front.direct_blob];
  const int shift_u = 3 * (fish.max_u - fish.min_u + 1), shift_v = 3 * (fish.max_v - fish.min_v + 1);
  const int width = traced.front.camera.pinhole().width(), height = traced.front.camera.pinhole().height();
  const int sign_u = fish.max_u + shift_u < width ? 1 : -1, sign_v = fish.max_v + shift_v < height ? 1 : -1;
  ObservedBlob moved = fish;
  moved.min_u += sign_u * shift_u;
  moved.max_u += sign_u * shift_u;
  moved.min_v += sign_v * shift_v;
  moved.max_v += sign_v * shift_v;
  for (Eigen::Vector2d& point : moved.points) point += Eigen::Vector2d(sign_u * shift_u, sign_v * shift_v);
  ASSERT_TRUE(moved.min_u > 0 && moved.max_u < width - 1 && moved.min_v > 0 && moved.max_v < height - 1)
      << "the moved blob must stay inside the image";
  AssociationOptions options;
  options.fish_length = traced.preset.fish_length;
  options.max_fish = 2;
  const std::vector<ObservedBlob> blobs = {fish, moved};
  const BlobAssociation result = AssociateBlobs({{&traced.front.camera, &blobs}}, traced.scene.tank, options);
  EXPECT_EQ(result.role[0][1], BlobRole::kFish);
  EXPECT_EQ(result.fish.size(), 2u);
}

TEST(AssociateBlobs, ABlobTheOtherViewWouldSeeButDoesNotIsNoFish) {
  // The fish's front blob, and a top view that shows nothing: searched in
  // the whole image it contradicts the front blob; searched in windows only
  // (elsewhere) it says nothing, and the front blob is a single-view fish.
  const TracedFish traced = TraceFish(Eigen::Vector3d(0.13, 0.09, 0.07), 0.5);
  ASSERT_GE(traced.front.direct_blob, 0);
  AssociationOptions options;
  options.fish_length = traced.preset.fish_length;
  const std::vector<ObservedBlob> front_blobs = {traced.front.blobs[traced.front.direct_blob]};
  const std::vector<ObservedBlob> nothing;
  const BlobAssociation searched = AssociateBlobs(
      {{&traced.front.camera, &front_blobs, true}, {&traced.top.camera, &nothing, true}}, traced.scene.tank, options);
  EXPECT_TRUE(searched.fish.empty());
  EXPECT_EQ(searched.role[0][0], BlobRole::kUnexplained);
  const BlobAssociation windowed = AssociateBlobs(
      {{&traced.front.camera, &front_blobs, true}, {&traced.top.camera, &nothing, false}}, traced.scene.tank, options);
  ASSERT_EQ(windowed.fish.size(), 1u);
  EXPECT_EQ(windowed.fish[0].blob_of_view[0], 0);
  // The top view's own blob of the fish, alone, agrees with the front blob's ray.
  const std::vector<ObservedBlob> top_blobs = {traced.top.blobs[traced.top.direct_blob]};
  const BlobAssociation both = AssociateBlobs(
      {{&traced.front.camera, &front_blobs, true}, {&traced.top.camera, &top_blobs, true}}, traced.scene.tank, options);
  ASSERT_EQ(both.fish.size(), 1u);
  EXPECT_EQ(both.fish[0].num_views, 2);
}

// A round blob of `radius` pixels (contour points and box) at the projection
// of `point`.
ObservedBlob RoundBlobAt(const RefractiveCamera& camera, const Eigen::Vector3d& point, int radius) {
  Eigen::Vector2d pixel;
  EXPECT_EQ(camera.Project(point, RefractionMethod::kExact, &pixel), Visibility::kOk);
  ObservedBlob blob;
  blob.area = static_cast<int>(kPi * radius * radius);
  for (int k = 0; k < 40; ++k) {
    const double angle = 2 * kPi * k / 40;
    blob.points.push_back(pixel + radius * Eigen::Vector2d(std::cos(angle), std::sin(angle)));
  }
  blob.min_u = static_cast<int>(std::floor(pixel.x())) - radius;
  blob.max_u = static_cast<int>(std::ceil(pixel.x())) + radius;
  blob.min_v = static_cast<int>(std::floor(pixel.y())) - radius;
  blob.max_v = static_cast<int>(std::ceil(pixel.y())) + radius;
  return blob;
}

// The front and top cameras of paper-dataset-1-small and two points in its water.
struct TwoPoints {
  DatasetPreset preset = FindDatasetPreset("paper-dataset-1-small");
  Scene scene = PresetScene(preset);
  RefractiveCamera front = scene.MakeRefractiveCamera(scene.CameraIndex("front"));
  RefractiveCamera top = scene.MakeRefractiveCamera(scene.CameraIndex("top"));
  std::vector<Eigen::Vector3d> points = {{0.07, 0.06, 0.05}, {0.19, 0.12, 0.10}};
};

TEST(AssociateBlobs, TwoFishArePairedAcrossViewsByTheirRays) {
  const TwoPoints set_up;
  const std::vector<Eigen::Vector3d>& points = set_up.points;
  std::vector<ObservedBlob> front_blobs = {RoundBlobAt(set_up.front, points[0], 5), RoundBlobAt(set_up.front, points[1], 5)};
  std::vector<ObservedBlob> top_blobs = {RoundBlobAt(set_up.top, points[1], 5), RoundBlobAt(set_up.top, points[0], 5)};  // other order
  AssociationOptions options;
  options.fish_length = set_up.preset.fish_length;
  options.max_fish = 2;
  const BlobAssociation result =
      AssociateBlobs({{&set_up.front, &front_blobs}, {&set_up.top, &top_blobs}}, set_up.scene.tank, options);
  ASSERT_EQ(result.fish.size(), 2u);
  for (const AssociatedFish& fish : result.fish) {
    EXPECT_EQ(fish.num_views, 2);
    EXPECT_EQ(fish.blob_of_view[1], 1 - fish.blob_of_view[0]);
    EXPECT_LT((fish.position - points[fish.blob_of_view[0]]).norm(), 1e-3);
  }
}

// The ray of a blob's contour centroid (BackProject).
Ray3d CentroidRay(const RefractiveCamera& camera, const ObservedBlob& blob) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& point : blob.points) sum += point;
  Ray3d ray;
  EXPECT_EQ(camera.BackProject(sum / static_cast<double>(blob.points.size()), RefractionMethod::kExact, &ray),
            Visibility::kOk);
  return ray;
}

// Where the lines of two rays pass closest: the middle of their common
// perpendicular (the least-squares point of two lines) and its length, twice
// the rays' distance from that point.
struct Approach {
  Eigen::Vector3d middle;
  double gap = 0.0;
};

Approach ClosestApproach(const Ray3d& a, const Ray3d& b) {
  const Eigen::Vector3d w = a.origin - b.origin;
  const double ab = a.direction.dot(b.direction), aw = a.direction.dot(w), bw = b.direction.dot(w);
  const double s = (ab * bw - aw) / (1.0 - ab * ab), t = (bw - ab * aw) / (1.0 - ab * ab);
  return {0.5 * (a.At(s) + b.At(t)), (a.At(s) - b.At(t)).norm()};
}

// Where the front ray of blob `front` and the top ray of blob `top` pass closest.
Approach FrontTopApproach(const TwoPoints& set_up, const ObservedBlob& front, const ObservedBlob& top) {
  return ClosestApproach(CentroidRay(set_up.front, front), CentroidRay(set_up.top, top));
}

// Round blobs of `radius[i]` pixels at the projections of `points[i]`, in that order.
std::vector<ObservedBlob> RoundBlobsAt(const RefractiveCamera& camera, const std::vector<Eigen::Vector3d>& points,
                                       const std::vector<int>& radius) {
  std::vector<ObservedBlob> blobs;
  for (size_t i = 0; i < points.size(); ++i) blobs.push_back(RoundBlobAt(camera, points[i], radius[i]));
  return blobs;
}

bool AllFishBlobs(const BlobAssociation& association) {
  for (const std::vector<BlobRole>& roles : association.role) {
    for (BlobRole role : roles) {
      if (role != BlobRole::kFish) return false;
    }
  }
  return true;
}

// Both cameras' centres lie in the plane x = 0.13, which holds their
// interface normals, so their refracted rays through points of that plane
// stay in it: fish there appear at the same u in both views, and every
// front ray meets every top ray.
TEST(AssociateBlobs, FishInLineForBothViewsPairUpEitherWayAsAlternatives) {
  TwoPoints set_up;
  const Eigen::Vector3d a(0.13, 0.05, 0.05), b(0.13, 0.13, 0.10);
  // Fish a looks larger, so the association takes its true pairing first.
  const std::vector<ObservedBlob> front_blobs = RoundBlobsAt(set_up.front, {b, a}, {5, 9});
  const std::vector<ObservedBlob> top_blobs = RoundBlobsAt(set_up.top, {a, b}, {9, 5});
  // The ghost pairings: front a with top b, front b with top a.
  const Approach ghost_ab = FrontTopApproach(set_up, front_blobs[1], top_blobs[1]);
  const Approach ghost_ba = FrontTopApproach(set_up, front_blobs[0], top_blobs[0]);
  const Eigen::AlignedBox3d water = set_up.scene.tank.WaterVolume();
  ASSERT_LT(ghost_ab.gap, 1e-4);
  ASSERT_LT(ghost_ba.gap, 1e-4);
  ASSERT_TRUE(water.contains(ghost_ab.middle) && water.contains(ghost_ba.middle))
      << "the set-up must make the ghost pairings meet in the water";
  AssociationOptions options;
  options.fish_length = set_up.preset.fish_length;
  options.max_fish = 2;
  const std::vector<BlobView> views = {{&set_up.front, &front_blobs}, {&set_up.top, &top_blobs}};
  const BlobAssociation result = AssociateBlobs(views, set_up.scene.tank, options);
  ASSERT_EQ(result.fish.size(), 2u);
  EXPECT_EQ(result.fish[0].blob_of_view, std::vector<int>({1, 0}));
  EXPECT_EQ(result.fish[1].blob_of_view, std::vector<int>({0, 1}));
  EXPECT_TRUE(AllFishBlobs(result));
  ASSERT_EQ(result.alternatives.size(), 2u);
  std::vector<std::vector<int>> pairings;
  for (const AssociatedFish& alternative : result.alternatives) {
    EXPECT_EQ(alternative.num_views, 2);
    pairings.push_back(alternative.blob_of_view);
    const Approach& ghost = alternative.blob_of_view[0] == 1 ? ghost_ab : ghost_ba;
    EXPECT_LT((alternative.position - ghost.middle).norm(), 1e-3);
  }
  std::sort(pairings.begin(), pairings.end());
  EXPECT_EQ(pairings, std::vector<std::vector<int>>({{0, 0}, {1, 1}}));

  // Room for one fish: fish b's blobs are no fish blobs, so no pairing with them is an alternative.
  options.max_fish = 1;
  const BlobAssociation one = AssociateBlobs(views, set_up.scene.tank, options);
  ASSERT_EQ(one.fish.size(), 1u);
  EXPECT_NE(one.role[0][0], BlobRole::kFish);
  EXPECT_NE(one.role[1][1], BlobRole::kFish);
  EXPECT_TRUE(one.alternatives.empty());

  // A scene with one fish has no alternatives.
  options.max_fish = 2;
  const std::vector<ObservedBlob> front_a = {front_blobs[1]}, top_a = {top_blobs[0]};
  const BlobAssociation single =
      AssociateBlobs({{&set_up.front, &front_a}, {&set_up.top, &top_a}}, set_up.scene.tank, options);
  ASSERT_EQ(single.fish.size(), 1u);
  EXPECT_EQ(single.fish[0].num_views, 2);
  EXPECT_TRUE(single.alternatives.empty());
}

// Fish a just below the surface, near the front window, fish b deep at the
// back, both in the cameras' plane x = 0.13: the front camera looks up at a,
// so a's front ray, continued, leaves the water through the surface above b.
struct GhostAboveTheSurface {
  TwoPoints set_up;
  Eigen::Vector3d a{0.13, 0.06, 0.14}, b{0.13, 0.16, 0.05};
  std::vector<ObservedBlob> front_blobs = RoundBlobsAt(set_up.front, {b, a}, {5, 9});
  std::vector<ObservedBlob> top_blobs = RoundBlobsAt(set_up.top, {a, b}, {9, 5});
  AssociationOptions options;
  GhostAboveTheSurface() {
    options.fish_length = set_up.preset.fish_length;
    options.max_fish = 2;
  }
  // The water grown by the association's margin.
  Eigen::AlignedBox3d GrownWater() const {
    const Eigen::AlignedBox3d water = set_up.scene.tank.WaterVolume();
    const Eigen::Vector3d margin = Eigen::Vector3d::Constant(options.water_margin_lengths * options.fish_length);
    return Eigen::AlignedBox3d(water.min() - margin, water.max() + margin);
  }
};

TEST(AssociateBlobs, APairingWhoseRaysMeetOutsideTheWaterIsNoAlternative) {
  const GhostAboveTheSurface scene;
  // Front a with top b meet above the surface, within the margin (so they
  // form a group); front b with top a meet in the water.
  const Approach outside = FrontTopApproach(scene.set_up, scene.front_blobs[1], scene.top_blobs[1]);
  const Approach inside = FrontTopApproach(scene.set_up, scene.front_blobs[0], scene.top_blobs[0]);
  ASSERT_LT(outside.gap, 1e-4);
  ASSERT_LT(inside.gap, 1e-4);
  ASSERT_GT(outside.middle.z(), scene.set_up.scene.tank.water_level) << "the set-up must meet above the surface";
  ASSERT_TRUE(scene.GrownWater().contains(outside.middle)) << "the set-up must meet within the margin";
  ASSERT_TRUE(scene.set_up.scene.tank.WaterVolume().contains(inside.middle));
  const BlobAssociation result =
      AssociateBlobs({{&scene.set_up.front, &scene.front_blobs}, {&scene.set_up.top, &scene.top_blobs}},
                     scene.set_up.scene.tank, scene.options);
  ASSERT_EQ(result.fish.size(), 2u);
  EXPECT_EQ(result.fish[0].blob_of_view, std::vector<int>({1, 0}));
  EXPECT_EQ(result.fish[1].blob_of_view, std::vector<int>({0, 1}));
  ASSERT_EQ(result.alternatives.size(), 1u);
  EXPECT_EQ(result.alternatives[0].blob_of_view, std::vector<int>({0, 0}));
}

TEST(HiddenBlobs, OnlyWhereTheRaysMeetInTheGrownWater) {
  // The front view shows fish a only; fish b, seen from above, may hide
  // behind it only where a's front ray meets b's top ray: above the surface,
  // within the margin.
  GhostAboveTheSurface scene;
  const std::vector<ObservedBlob> front_a = {scene.front_blobs[1]};
  const std::vector<BlobView> views = {{&scene.set_up.front, &front_a}, {&scene.set_up.top, &scene.top_blobs}};
  const Tank& tank = scene.set_up.scene.tank;
  const BlobAssociation association = AssociateBlobs(views, tank, scene.options);
  ASSERT_EQ(association.fish.size(), 2u);
  ASSERT_EQ(association.fish[1].blob_of_view, std::vector<int>({-1, 1}));
  ASSERT_TRUE(AllFishBlobs(association));
  const Approach meeting = FrontTopApproach(scene.set_up, front_a[0], scene.top_blobs[1]);
  ASSERT_GT(meeting.middle.z(), tank.water_level + 5e-4) << "the set-up must meet above the surface";
  ASSERT_TRUE(scene.GrownWater().contains(meeting.middle));
  EXPECT_EQ(HiddenBlobs(association, views, {-1, 1}, tank, scene.options), std::vector<int>({0, -1}));
  scene.options.water_margin_lengths = 0.0;
  EXPECT_EQ(HiddenBlobs(association, views, {-1, 1}, tank, scene.options), std::vector<int>({-1, -1}));
}

// Fish b 4 cm behind fish a on a's front centroid ray: the front view shows
// them as one blob, the top view as two. Fish c is elsewhere, seen in both.
struct FishBehindFish {
  TwoPoints set_up;
  Eigen::Vector3d a{0.13, 0.05, 0.06}, b, c{0.23, 0.11, 0.06};
  ObservedBlob front_ab = RoundBlobAt(set_up.front, a, 9), front_c = RoundBlobAt(set_up.front, c, 7);
  std::vector<ObservedBlob> top_blobs;
  AssociationOptions options;
  FishBehindFish() {
    const Ray3d ray = CentroidRay(set_up.front, front_ab);
    b = ray.At((a - ray.origin).dot(ray.direction) + 0.04);
    top_blobs = RoundBlobsAt(set_up.top, {a, b, c}, {9, 5, 7});
    options.fish_length = set_up.preset.fish_length;
    options.max_fish = 3;
  }
  double Tolerance() const { return options.ray_tolerance_lengths * options.fish_length; }
};

TEST(HiddenBlobs, AFishBehindAnotherHidesInItsBlob) {
  const FishBehindFish scene;
  const Tank& tank = scene.set_up.scene.tank;
  ASSERT_TRUE(tank.WaterVolume().contains(scene.b));
  const std::vector<ObservedBlob> front_blobs = {scene.front_c, scene.front_ab};
  const std::vector<BlobView> views = {{&scene.set_up.front, &front_blobs}, {&scene.set_up.top, &scene.top_blobs}};
  const BlobAssociation association = AssociateBlobs(views, tank, scene.options);
  ASSERT_EQ(association.fish.size(), 3u);
  EXPECT_EQ(association.fish[0].blob_of_view, std::vector<int>({1, 0}));  // a
  EXPECT_EQ(association.fish[1].blob_of_view, std::vector<int>({0, 2}));  // c
  ASSERT_EQ(association.fish[2].blob_of_view, std::vector<int>({-1, 1}));  // b, from above only
  ASSERT_TRUE(AllFishBlobs(association));
  // c's front ray passes far from b's top ray: their least-squares point is
  // more than the tolerance from each.
  ASSERT_GT(FrontTopApproach(scene.set_up, scene.front_c, scene.top_blobs[1]).gap, 2 * scene.Tolerance());

  EXPECT_EQ(HiddenBlobs(association, views, {-1, 1}, tank, scene.options), std::vector<int>({1, -1}));
  // Fish with a blob in every view hide nowhere, though a's front ray meets
  // its own.
  EXPECT_EQ(HiddenBlobs(association, views, {1, 0}, tank, scene.options), std::vector<int>({-1, -1}));
  EXPECT_EQ(HiddenBlobs(association, views, {0, 2}, tank, scene.options), std::vector<int>({-1, -1}));
  // A mirror image or an unexplained blob is never the hiding place.
  for (BlobRole role : {BlobRole::kMirrorImage, BlobRole::kUnexplained}) {
    BlobAssociation changed = association;
    changed.role[0][1] = role;
    EXPECT_EQ(HiddenBlobs(changed, views, {-1, 1}, tank, scene.options), std::vector<int>({-1, -1}))
        << BlobRoleName(role);
  }

  // The front view misses a and b: c's blob, far from b's top ray, is no hiding place.
  const std::vector<ObservedBlob> front_c = {scene.front_c};
  const std::vector<BlobView> missed = {{&scene.set_up.front, &front_c}, {&scene.set_up.top, &scene.top_blobs}};
  const BlobAssociation without = AssociateBlobs(missed, tank, scene.options);
  ASSERT_EQ(without.fish.size(), 3u);
  ASSERT_TRUE(AllFishBlobs(without));
  EXPECT_EQ(HiddenBlobs(without, missed, {-1, 1}, tank, scene.options), std::vector<int>({-1, -1}));
}

TEST(HiddenBlobs, TheFishBlobWhoseRayMeetsBestWithinTheTolerance) {
  // Beside the blob of a and b, a front blob of a fish 1 cm to the side of b
  // (built by hand: both front blobs are fish blobs).
  FishBehindFish scene;
  const Tank& tank = scene.set_up.scene.tank;
  const Eigen::Vector3d side = scene.b + Eigen::Vector3d(0.01, 0.0, 0.0);
  const std::vector<ObservedBlob> front_blobs = {RoundBlobAt(scene.set_up.front, side, 9), scene.front_ab};
  const std::vector<BlobView> views = {{&scene.set_up.front, &front_blobs}, {&scene.set_up.top, &scene.top_blobs}};
  BlobAssociation association;
  association.fish = {{{1, 0}, scene.a, 2}, {{0, -1}, side, 1}, {{-1, 1}, Eigen::Vector3d::Zero(), 1}};
  association.role = {{BlobRole::kFish, BlobRole::kFish}, {BlobRole::kFish, BlobRole::kFish, BlobRole::kFish}};
  const Approach beside = FrontTopApproach(scene.set_up, front_blobs[0], scene.top_blobs[1]);
  const Approach behind = FrontTopApproach(scene.set_up, front_blobs[1], scene.top_blobs[1]);
  ASSERT_TRUE(tank.WaterVolume().contains(beside.middle));
  ASSERT_LT(0.5 * beside.gap, scene.Tolerance()) << "the blob beside must be a hiding place too";
  ASSERT_LT(behind.gap, 0.5 * beside.gap);
  EXPECT_EQ(HiddenBlobs(association, views, {-1, 1}, tank, scene.options), std::vector<int>({1, -1}));
  // Without the better blob (a mirror image), the one beside.
  association.role[0][1] = BlobRole::kMirrorImage;
  EXPECT_EQ(HiddenBlobs(association, views, {-1, 1}, tank, scene.options), std::vector<int>({0, -1}));
  // Unless the tolerance is below its rays' distance from their meeting point.
  scene.options.ray_tolerance_lengths = 0.9 * 0.5 * beside.gap / scene.options.fish_length;
  EXPECT_EQ(HiddenBlobs(association, views, {-1, 1}, tank, scene.options), std::vector<int>({-1, -1}));
  scene.options.ray_tolerance_lengths = 1.1 * 0.5 * beside.gap / scene.options.fish_length;
  EXPECT_EQ(HiddenBlobs(association, views, {-1, 1}, tank, scene.options), std::vector<int>({0, -1}));
}

}  // namespace
}  // namespace fishmocap
