// Mirror-image rejection against the synth ray tracer: pixels whose backward
// ray reaches the fish directly form the fish's blob, pixels whose ray reaches
// it after a total internal reflection form its mirror image. The association
// must keep the first and reject the second, with two views and with one.
#include "fishmocap/imaging/blob_association.h"

#include <cstdio>

#include <gtest/gtest.h>

#include "fishmocap/model/species.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/mask_renderer.h"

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
  FishModel model = MakeSpeciesModel(preset.species);
  const double length = model.Bounds()[1].x() - model.Bounds()[0].x();
  ScaleModel(preset.fish_length / length, &model);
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

INSTANTIATE_TEST_SUITE_P(Yaws, MirrorImages, ::testing::Values(0.0, 0.8, -0.8));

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

INSTANTIATE_TEST_SUITE_P(Yaws, WallMirrorImagesInBothViews, ::testing::Values(M_PI / 2, 1.32));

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

TEST(AssociateBlobs, TwoFishArePairedAcrossViewsByTheirRays) {
  const DatasetPreset& preset = FindDatasetPreset("paper-dataset-1-small");
  const Scene scene = PresetScene(preset);
  const RefractiveCamera front = scene.MakeRefractiveCamera(scene.CameraIndex("front"));
  const RefractiveCamera top = scene.MakeRefractiveCamera(scene.CameraIndex("top"));
  // Two small square blobs per view at the projections of two points.
  const std::vector<Eigen::Vector3d> points = {{0.07, 0.06, 0.05}, {0.19, 0.12, 0.10}};
  auto blob_at = [](const RefractiveCamera& camera, const Eigen::Vector3d& point) {
    Eigen::Vector2d pixel;
    EXPECT_EQ(camera.Project(point, RefractionMethod::kExact, &pixel), Visibility::kOk);
    ObservedBlob blob;
    blob.area = 100;
    for (int k = 0; k < 40; ++k) {
      const double angle = 2 * M_PI * k / 40;
      blob.points.push_back(pixel + 5.0 * Eigen::Vector2d(std::cos(angle), std::sin(angle)));
    }
    blob.min_u = static_cast<int>(std::round(pixel.x())) - 5;
    blob.max_u = blob.min_u + 10;
    blob.min_v = static_cast<int>(std::round(pixel.y())) - 5;
    blob.max_v = blob.min_v + 10;
    return blob;
  };
  std::vector<ObservedBlob> front_blobs = {blob_at(front, points[0]), blob_at(front, points[1])};
  std::vector<ObservedBlob> top_blobs = {blob_at(top, points[1]), blob_at(top, points[0])};  // other order
  AssociationOptions options;
  options.fish_length = preset.fish_length;
  options.max_fish = 2;
  const BlobAssociation result = AssociateBlobs({{&front, &front_blobs}, {&top, &top_blobs}}, scene.tank, options);
  ASSERT_EQ(result.fish.size(), 2u);
  for (const AssociatedFish& fish : result.fish) {
    EXPECT_EQ(fish.num_views, 2);
    EXPECT_EQ(fish.blob_of_view[1], 1 - fish.blob_of_view[0]);
    EXPECT_LT((fish.position - points[fish.blob_of_view[0]]).norm(), 1e-3);
  }
}

}  // namespace
}  // namespace fishmocap
