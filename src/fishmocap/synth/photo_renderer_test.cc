#include "fishmocap/synth/photo_renderer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "fishmocap/model/species.h"
#include "fishmocap/synth/degradations.h"
#include "fishmocap/synth/mask_renderer.h"
#include "fishmocap/synth/tank_tracer.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// A camera at `center` (world frame) looking along `forward`, image "down"
// towards `down`; 3 : 4 of a 1920×1080, f = 1400 px camera's field of view.
SceneCamera MakeCamera(const Eigen::Vector3d& forward, const Eigen::Vector3d& down, const Eigen::Vector3d& center,
                       ViewThrough view_through, int width, int height) {
  Eigen::Matrix3d rows;
  rows.row(2) = forward.normalized();
  rows.row(1) = (down - down.dot(rows.row(2).transpose()) * rows.row(2).transpose()).normalized();
  rows.row(0) = rows.row(1).cross(rows.row(2));
  SceneCamera camera;
  camera.name = "camera";
  const double f = 1400.0 * width / 1920.0;
  camera.pinhole = PinholeCamera(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0,
                                 {-0.05, 0.01, 0, 0, 0, 0, 0, 0});
  const Eigen::Quaterniond rotation(rows);
  camera.cam_from_world = Rigid3d(rotation, -(rotation * center));
  camera.view_through = view_through;
  return camera;
}

// The front camera of reference dataset 1's tank (26 × 18 × 17 cm, water 15 cm).
SceneCamera FrontCamera(int width, int height) {
  return MakeCamera(Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitZ(), {0.13, -0.31, 0.085}, ViewThrough::kFront,
                    width, height);
}

SceneCamera TopCamera(int width, int height) {
  return MakeCamera(-Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitY(), {0.13, 0.09, 0.60},
                    ViewThrough::kWaterSurface, width, height);
}

// One posed fish: its world-frame mesh, its texture and its fin triangles.
struct TestFish {
  TriangleMesh mesh;
  FishAppearance appearance;
};

// The built-in female sailfin molly in its rest shape, turned by `yaw` about
// the vertical and with its root joint at `root` (world frame).
TestFish MakeFish(const Eigen::Vector3d& root, double yaw, uint64_t pattern_seed = 0) {
  static const FishModel model = MakeSpeciesModel("sailfin_molly_female");
  const Eigen::Matrix3d world_from_body = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  TestFish fish;
  for (const Vertex& vertex : model.vertices) {
    fish.mesh.vertices.push_back(world_from_body * vertex.position + root);
    fish.appearance.body_coordinates.push_back(vertex.position);
  }
  for (const MeshGroup& group : model.groups) {
    for (const Eigen::Vector3i& triangle : group.triangles) {
      fish.mesh.triangles.push_back(triangle);
      fish.appearance.fin_triangles.push_back(group.name == "body" ? 0 : 1);
    }
  }
  fish.appearance.pattern_seed = pattern_seed;
  return fish;
}

// Meshes, appearances and their intersector for one frame.
struct Frame {
  std::vector<TriangleMesh> meshes;
  std::vector<FishAppearance> appearances;
  MeshIntersector intersector;
  explicit Frame(const std::vector<TestFish>& fish) {
    for (const TestFish& one : fish) {
      meshes.push_back(one.mesh);
      appearances.push_back(one.appearance);
    }
    intersector.SetMeshes(meshes);
  }
};

PhotoRenderOptions QuietOptions() {
  PhotoRenderOptions options;
  options.noise_seed = 5;
  options.num_threads = 2;
  return options;
}

// Sum over the channels of |a − b| at pixel i.
int ColorDifference(const Image8& a, const Image8& b, size_t i) {
  int sum = 0;
  for (int c = 0; c < 3; ++c) sum += std::abs(int(a.data[3 * i + c]) - int(b.data[3 * i + c]));
  return sum;
}

cv::Mat ToMat(const std::vector<uint8_t>& mask, int width, int height) {
  cv::Mat mat(height, width, CV_8U);
  for (size_t i = 0; i < mask.size(); ++i) mat.data[i] = mask[i] ? 255 : 0;
  return mat;
}

cv::Mat Dilate(const cv::Mat& mask, int radius) {
  cv::Mat result;
  cv::dilate(mask, result, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1)));
  return result;
}

cv::Mat Erode(const cv::Mat& mask, int radius) {
  cv::Mat result;
  cv::erode(mask, result, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1)));
  return result;
}

int CountComponents(const std::vector<uint8_t>& mask, int width, int height) {
  cv::Mat labels;
  return cv::connectedComponents(ToMat(mask, width, height), labels, 8) - 1;
}

// Where FISHMOCAP_WRITE_IMAGES names a folder, images go to FOLDER/NAME.png.
void MaybeWrite(const Image8& image, const std::string& name) {
  const char* folder = std::getenv("FISHMOCAP_WRITE_IMAGES");
  if (folder == nullptr) return;
  std::filesystem::create_directories(folder);
  WriteImage(std::filesystem::path(folder) / (name + ".png"), image);
}

Image8 MaskAsImage(const std::vector<uint8_t>& mask, int width, int height) {
  Image8 image(width, height, 3);
  for (size_t i = 0; i < mask.size(); ++i) image.data[3 * i] = image.data[3 * i + 1] = image.data[3 * i + 2] = mask[i] ? 255 : 0;
  return image;
}

constexpr int kWidth = 960, kHeight = 540;

TEST(FindNextFace, Nominal) {
  const Tank tank;
  const TankMedia media(tank);
  const double t = tank.glass_thickness;
  // Straight in through the front window, below the water level.
  FaceEvent face = FindNextFace(media, {0.1, -0.3, 0.05}, Eigen::Vector3d::UnitY(), Medium::kAir);
  ASSERT_TRUE(face.found);
  EXPECT_NEAR(face.distance, 0.3 - t, 1e-12);
  EXPECT_EQ(face.next, Medium::kGlass);
  EXPECT_EQ(face.normal, Eigen::Vector3d(0, -1, 0));
  face = FindNextFace(media, face.point, Eigen::Vector3d::UnitY(), Medium::kGlass);
  EXPECT_NEAR(face.point.y(), 0.0, 1e-12);
  EXPECT_EQ(face.next, Medium::kWater);
  // Along the water towards the right wall: the planes of the front and back
  // windows' outer faces lie behind; the next boundary is the right wall.
  face = FindNextFace(media, {0.1, 0.09, 0.05}, Eigen::Vector3d::UnitX(), Medium::kWater);
  EXPECT_NEAR(face.distance, tank.inner_size.x() - 0.1, 1e-12);
  EXPECT_EQ(face.normal, Eigen::Vector3d(-1, 0, 0));
  // Upwards out of the water, through the air inside the tank and over the
  // rim: the plane z = H separates air from air there, so only the surface counts.
  face = FindNextFace(media, {0.1, 0.09, 0.05}, Eigen::Vector3d::UnitZ(), Medium::kWater);
  EXPECT_NEAR(face.point.z(), tank.water_level, 1e-12);
  EXPECT_EQ(face.next, Medium::kAir);
  EXPECT_FALSE(FindNextFace(media, face.point, Eigen::Vector3d::UnitZ(), Medium::kAir).found);
}

TEST(PhotoRenderer, Nominal) {
  const Tank tank;
  const TankMedia media(tank);
  const SceneCamera camera = FrontCamera(kWidth, kHeight);
  Frame frame({MakeFish({0.14, 0.09, 0.08}, /*yaw=*/0.3)});
  Frame empty({});
  const PhotoRenderOptions options = QuietOptions();
  const Image8 photo = RenderPhoto(media, camera, frame.meshes, frame.appearances, frame.intersector, options);
  const Image8 background = RenderPhoto(media, camera, empty.meshes, empty.appearances, empty.intersector, options);
  ASSERT_EQ(photo.width, kWidth);
  ASSERT_EQ(photo.data.size(), size_t(kWidth) * kHeight * 3);
  MaybeWrite(photo, "nominal_front");
  MaskRenderOptions mask_options;
  const RenderedMasks masks = RenderMasks(media, camera, frame.intersector, mask_options);
  // Inside the mask (away from the blurred boundary) the fish replaces the background.
  const cv::Mat inner = Erode(ToMat(masks.fish_id, kWidth, kHeight), 2);
  int inside = 0, differing = 0;
  for (size_t i = 0; i < masks.fish_id.size(); ++i) {
    if (!inner.data[i]) continue;
    ++inside;
    differing += ColorDifference(photo, background, i) > 20;
  }
  ASSERT_GT(inside, 400);
  std::printf("[ figures  ] fish pixels %d, differing from the background %.1f %%\n", inside, 100.0 * differing / inside);
  EXPECT_GT(differing, 0.95 * inside);
  // The background itself is textured, not flat.
  cv::Scalar mean, deviation;
  cv::meanStdDev(cv::Mat(kHeight, kWidth, CV_8UC3, const_cast<uint8_t*>(background.data.data())), mean, deviation);
  EXPECT_GT(deviation[0] + deviation[1] + deviation[2], 30.0);
}

TEST(PhotoRenderer, DeterministicAndIndependentOfThreadCount) {
  const TankMedia media{Tank{}};
  const SceneCamera camera = FrontCamera(320, 180);
  Frame frame({MakeFish({0.12, 0.08, 0.07}, /*yaw=*/-0.4)});
  PhotoRenderOptions options = QuietOptions();
  options.noise_sigma = 3.0;
  options.num_threads = 1;
  const Image8 one_thread = RenderPhoto(media, camera, frame.meshes, frame.appearances, frame.intersector, options);
  options.num_threads = 2;
  const Image8 two_threads = RenderPhoto(media, camera, frame.meshes, frame.appearances, frame.intersector, options);
  const Image8 again = RenderPhoto(media, camera, frame.meshes, frame.appearances, frame.intersector, options);
  EXPECT_EQ(one_thread.data, two_threads.data);
  EXPECT_EQ(two_threads.data, again.data);
  // With the camera's background rendered once: the same image.
  const PhotoBackground background(media, camera, options);
  const Image8 cached =
      RenderPhoto(media, camera, frame.meshes, frame.appearances, frame.intersector, options, &background);
  EXPECT_EQ(cached.data, again.data);
  options.noise_seed += 1;
  const Image8 other_seed = RenderPhoto(media, camera, frame.meshes, frame.appearances, frame.intersector, options);
  EXPECT_NE(other_seed.data, again.data);
}

TEST(PhotoRenderer, RejectsInvalidInput) {
  const TankMedia media{Tank{}};
  const SceneCamera camera = FrontCamera(64, 36);
  Frame frame({MakeFish({0.12, 0.08, 0.07}, /*yaw=*/0.0)});
  PhotoRenderOptions options;
  options.blur_sigma = -1;
  EXPECT_THROW(options.Check(), Error);
  EXPECT_THROW(RenderPhoto(media, camera, frame.meshes, {}, frame.intersector, PhotoRenderOptions()), Error);
  const PhotoBackground background(media, camera, PhotoRenderOptions());
  EXPECT_THROW(RenderPhoto(media, FrontCamera(64, 40), frame.meshes, frame.appearances, frame.intersector,
                           PhotoRenderOptions(), &background),
               Error) << "another camera's background";
  PhotoRenderOptions no_fresnel;
  no_fresnel.fresnel_reflections = false;
  EXPECT_THROW(RenderPhoto(media, camera, frame.meshes, frame.appearances, frame.intersector, no_fresnel, &background),
               Error);
  std::vector<FishAppearance> wrong = frame.appearances;
  wrong[0].fin_triangles.pop_back();
  EXPECT_THROW(RenderPhoto(media, camera, frame.meshes, wrong, frame.intersector, PhotoRenderOptions()), Error);
}

// A fish close to the right wall, seen by the front camera, is mirrored in the
// wall (total internal reflection at its outer face and Fresnel reflection);
// the mirror image shows in the photo but not in the mask.
TEST(PhotoRenderer, MirrorImageNearSideWallIsNotInTheMask) {
  const Tank tank;
  const TankMedia media(tank);
  const SceneCamera camera = FrontCamera(kWidth, kHeight);
  Frame frame({MakeFish({tank.inner_size.x() - 0.012, 0.14, 0.08}, /*yaw=*/kPi / 2 - 0.1)});
  Frame empty({});
  const RenderedMasks masks = RenderMasks(media, camera, frame.intersector, MaskRenderOptions());
  const cv::Mat near_fish = Dilate(ToMat(masks.fish_id, kWidth, kHeight), 4);
  int mask_area = 0;
  for (uint8_t id : masks.fish_id) mask_area += id != 0;
  ASSERT_GT(mask_area, 100);
  for (const bool fresnel : {true, false}) {
    PhotoRenderOptions options = QuietOptions();
    options.fresnel_reflections = fresnel;
    const Image8 photo = RenderPhoto(media, camera, frame.meshes, frame.appearances, frame.intersector, options);
    const Image8 background = RenderPhoto(media, camera, empty.meshes, empty.appearances, empty.intersector, options);
    MaybeWrite(photo, fresnel ? "side_wall_fresnel" : "side_wall_no_fresnel");
    int mirror = 0, faint = 0;
    for (size_t i = 0; i < masks.fish_id.size(); ++i) {
      if (near_fish.data[i]) continue;
      const int difference = ColorDifference(photo, background, i);
      mirror += difference > 20;
      faint += difference > 4;
    }
    std::printf("[ figures  ] Fresnel %s: mask %d px, mirror image %d px (difference > 20), %d px (> 4)\n",
                fresnel ? "on " : "off", mask_area, mirror, faint);
    EXPECT_GT(mirror, mask_area / 2) << "fresnel " << fresnel;
  }
}

TEST(PhotoRenderer, TopCameraSeesFishOverGravel) {
  const TankMedia media{Tank{}};
  const SceneCamera camera = TopCamera(kWidth, kHeight);
  Frame frame({MakeFish({0.10, 0.10, 0.06}, /*yaw=*/0.5, /*pattern_seed=*/1),
               MakeFish({0.17, 0.06, 0.11}, /*yaw=*/2.5, /*pattern_seed=*/2)});
  const Image8 photo = RenderPhoto(media, camera, frame.meshes, frame.appearances, frame.intersector, QuietOptions());
  MaybeWrite(photo, "top_two_fish");
  const RenderedMasks masks = RenderMasks(media, camera, frame.intersector, MaskRenderOptions());
  int first = 0, second = 0;
  for (uint8_t id : masks.fish_id) first += id == 1, second += id == 2;
  EXPECT_GT(first, 200);
  EXPECT_GT(second, 200);
}

// The part [u0, u0 + width) × [v0, v0 + height) of an image, each pixel
// repeated `zoom` times along both axes.
Image8 Crop(const Image8& image, int u0, int v0, int width, int height, int zoom) {
  Image8 crop(width * zoom, height * zoom, 3);
  for (int v = 0; v < crop.height; ++v) {
    for (int u = 0; u < crop.width; ++u) {
      const size_t from = (size_t(v0 + v / zoom) * image.width + (u0 + u / zoom)) * 3;
      for (int c = 0; c < 3; ++c) crop.data[(size_t(v) * crop.width + u) * 3 + c] = image.data[from + c];
    }
  }
  return crop;
}

// Full-size photos to look at; only with FISHMOCAP_WRITE_IMAGES set.
TEST(PhotoRenderer, WritesFullSizeImagesWhenAsked) {
  if (std::getenv("FISHMOCAP_WRITE_IMAGES") == nullptr) GTEST_SKIP() << "FISHMOCAP_WRITE_IMAGES not set";
  const Tank tank;
  const TankMedia media(tank);
  Frame frame({MakeFish({0.12, 0.07, 0.08}, /*yaw=*/0.3, /*pattern_seed=*/1),
               MakeFish({tank.inner_size.x() - 0.012, 0.14, 0.11}, /*yaw=*/kPi / 2 - 0.1, /*pattern_seed=*/2),
               MakeFish({0.06, 0.12, 0.03}, /*yaw=*/2.8, /*pattern_seed=*/3)});
  PhotoRenderOptions options = QuietOptions();
  options.num_threads = 1;
  const auto start = std::chrono::steady_clock::now();
  const Image8 front = RenderPhoto(media, FrontCamera(1920, 1080), frame.meshes, frame.appearances,
                                     frame.intersector, options);
  std::printf("[ figures  ] 1920×1080 front photo, 3 fish, Fresnel on, 1 thread: %.2f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  const PhotoBackground background(media, FrontCamera(1920, 1080), options);
  const auto cached_start = std::chrono::steady_clock::now();
  const Image8 cached = RenderPhoto(media, FrontCamera(1920, 1080), frame.meshes, frame.appearances,
                                      frame.intersector, options, &background);
  std::printf("[ figures  ] the same with the camera's PhotoBackground: %.2f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - cached_start).count());
  EXPECT_EQ(cached.data, front.data);
  options.num_threads = 2;
  MaybeWrite(front, "full_front");
  MaybeWrite(Crop(front, 760, 380, 400, 220, 2), "full_front_crop");
  const Image8 top = RenderPhoto(media, TopCamera(1920, 1080), frame.meshes, frame.appearances,
                                   frame.intersector, options);
  MaybeWrite(top, "full_top");
  MaybeWrite(Crop(top, 700, 380, 320, 200, 3), "full_top_crop");
  // Looking up at the surface from below the water line through the front window.
  const SceneCamera low = MakeCamera(Eigen::Vector3d(0, 1, 0.45), -Eigen::Vector3d::UnitZ(), {0.13, -0.25, 0.02},
                                     ViewThrough::kFront, 1920, 1080);
  MaybeWrite(RenderPhoto(media, low, frame.meshes, frame.appearances, frame.intersector, options), "full_low_up");
}

// A rendered fish mask for the degradation tests.
std::vector<uint8_t> FishMask(const Eigen::Vector3d& root, double yaw) {
  const TankMedia media{Tank{}};
  Frame frame({MakeFish(root, yaw)});
  return RenderMasks(media, FrontCamera(kWidth, kHeight), frame.intersector, MaskRenderOptions()).fish_id;
}

int Area(const std::vector<uint8_t>& mask) {
  int area = 0;
  for (uint8_t value : mask) area += value != 0;
  return area;
}

TEST(MaskDegradation, JitterMovesTheBoundaryByAtMostTheAmplitude) {
  const std::vector<uint8_t> mask = FishMask({0.13, 0.06, 0.08}, 0.2);
  MaskDegradationOptions options;
  options.jitter_amplitude = 3.0;
  options.seed = 9;
  const std::vector<uint8_t> jittered = DegradeMask(mask, kWidth, kHeight, options, /*frame=*/0);
  // Brute force: a changed pixel lies within the amplitude (+ half a pixel,
  // the boundary lies between pixel centres) of a pixel of the other class.
  const int reach = static_cast<int>(std::ceil(options.jitter_amplitude + 0.5));
  int grown = 0, shrunk = 0, too_far = 0;
  double farthest = 0;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const bool before = mask[v * kWidth + u] != 0, after = jittered[v * kWidth + u] != 0;
      if (before == after) continue;
      (after ? grown : shrunk) += 1;
      double nearest = 1e9;
      for (int dv = -reach; dv <= reach; ++dv) {
        for (int du = -reach; du <= reach; ++du) {
          const int uu = u + du, vv = v + dv;
          if (uu < 0 || vv < 0 || uu >= kWidth || vv >= kHeight) continue;
          if ((mask[vv * kWidth + uu] != 0) != before) nearest = std::min(nearest, std::hypot(du, dv));
        }
      }
      farthest = std::max(farthest, nearest);
      too_far += nearest > options.jitter_amplitude + 0.5;
    }
  }
  std::printf("[ figures  ] jitter ±%.0f px: %d px grown, %d px shrunk, farthest change %.2f px from the boundary\n",
              options.jitter_amplitude, grown, shrunk, farthest);
  EXPECT_EQ(too_far, 0);
  EXPECT_GT(grown, 20);
  EXPECT_GT(shrunk, 20);
  EXPECT_EQ(DegradeMask(mask, kWidth, kHeight, options, /*frame=*/0), jittered);
  EXPECT_NE(DegradeMask(mask, kWidth, kHeight, options, /*frame=*/1), jittered);
}

TEST(MaskDegradation, HolesReduceTheAreaInsideTheMask) {
  const std::vector<uint8_t> mask = FishMask({0.13, 0.06, 0.08}, 0.2);
  MaskDegradationOptions options;
  options.num_holes = 3;
  options.hole_min_radius = 3;
  options.hole_max_radius = 5;
  const std::vector<uint8_t> holed = DegradeMask(mask, kWidth, kHeight, options, /*frame=*/4);
  for (size_t i = 0; i < mask.size(); ++i) ASSERT_TRUE(mask[i] || !holed[i]) << "a hole added pixels";
  std::printf("[ figures  ] 3 holes: area %d -> %d px\n", Area(mask), Area(holed));
  EXPECT_LT(Area(holed), Area(mask) - 3 * 20);  // each hole removes at least about π·3² px unless clipped
}

TEST(MaskDegradation, BlobsAddComponents) {
  const std::vector<uint8_t> mask = FishMask({0.13, 0.06, 0.08}, 0.2);
  MaskDegradationOptions options;
  options.num_blobs = 4;
  options.seed = 3;
  const std::vector<uint8_t> blobbed = DegradeMask(mask, kWidth, kHeight, options, /*frame=*/2);
  for (size_t i = 0; i < mask.size(); ++i) ASSERT_TRUE(!mask[i] || blobbed[i]) << "a blob removed fish pixels";
  const int before = CountComponents(mask, kWidth, kHeight), after = CountComponents(blobbed, kWidth, kHeight);
  std::printf("[ figures  ] 4 blobs: components %d -> %d, area %d -> %d px\n", before, after, Area(mask),
              Area(blobbed));
  EXPECT_EQ(after, before + 4);
  if (std::getenv("FISHMOCAP_WRITE_IMAGES")) {
    MaskDegradationOptions all;
    all.jitter_amplitude = 2;
    all.num_holes = 2;
    all.num_blobs = 3;
    MaybeWrite(MaskAsImage(DegradeMask(mask, kWidth, kHeight, all, /*frame=*/0), kWidth, kHeight), "mask_degraded");
    MaybeWrite(MaskAsImage(mask, kWidth, kHeight), "mask_clean");
  }
}

TEST(MaskDegradation, FinsGoMissingInChosenFramesAndRegions) {
  const TankMedia media{Tank{}};
  const SceneCamera camera = FrontCamera(kWidth, kHeight);
  const TestFish fish = MakeFish({0.13, 0.06, 0.08}, 0.2);
  const std::vector<TriangleMesh> meshes = {fish.mesh};
  const std::vector<std::vector<uint8_t>> fins = {fish.appearance.fin_triangles};
  auto mask_area = [&](const std::vector<TriangleMesh>& chosen) {
    MeshIntersector intersector;
    intersector.SetMeshes(chosen);
    return Area(RenderMasks(media, camera, intersector, MaskRenderOptions()).fish_id);
  };
  FinDropoutOptions options;
  EXPECT_EQ(MeshesWithMissingFins(meshes, fins, options, 0)[0].triangles.size(), fish.mesh.triangles.size());
  options.region = Eigen::AlignedBox3d(Eigen::Vector3d(0.08, 0.0, 0.0), Eigen::Vector3d(0.18, 0.09, 0.15));
  const std::vector<TriangleMesh> without = MeshesWithMissingFins(meshes, fins, options, 0);
  const int full = mask_area(meshes), body_only = mask_area(without);
  std::printf("[ figures  ] mask with fins %d px, without %d px\n", full, body_only);
  EXPECT_LT(body_only, 0.9 * full);
  EXPECT_GT(body_only, 0.4 * full);
  // Frames drawn with the given probability.
  options.region = Eigen::AlignedBox3d();
  options.frame_probability = 0.3;
  int dropped = 0;
  for (int f = 0; f < 400; ++f) {
    dropped += MeshesWithMissingFins(meshes, fins, options, f)[0].triangles.size() < fish.mesh.triangles.size();
  }
  EXPECT_NEAR(dropped / 400.0, 0.3, 0.07);
}

TEST(PerturbScene, ErrorsHaveTheRequestedSize) {
  Scene scene;
  scene.cameras = {FrontCamera(1920, 1080), TopCamera(1920, 1080)};
  SceneErrorOptions options;
  const Scene same = PerturbScene(scene, options);
  EXPECT_EQ(same.tank.glass_thickness, scene.tank.glass_thickness);
  EXPECT_LT((same.cameras[0].cam_from_world.translation - scene.cameras[0].cam_from_world.translation).norm(), 1e-15);
  options.camera_rotation = 0.002;
  options.camera_translation = 0.001;
  options.focal_length = 0.01;
  options.principal_point = 2.0;
  options.glass_thickness = 0.0005;
  options.water_level = 0.002;
  options.seed = 11;
  // Over many seeds the errors have about the requested deviations.
  double centre_error = 0, angle_error = 0, focal_error = 0, level_error = 0;
  constexpr int kTrials = 200;
  for (int trial = 0; trial < kTrials; ++trial) {
    options.seed = trial;
    const Scene perturbed = PerturbScene(scene, options);
    const SceneCamera& before = scene.cameras[0];
    const SceneCamera& after = perturbed.cameras[0];
    centre_error += (after.cam_from_world.Inverse().translation - before.cam_from_world.Inverse().translation)
                        .squaredNorm();
    angle_error += std::pow(after.cam_from_world.rotation.angularDistance(before.cam_from_world.rotation), 2);
    focal_error += std::pow(after.pinhole.fx() / before.pinhole.fx() - 1, 2);
    level_error += std::pow(perturbed.tank.water_level - scene.tank.water_level, 2);
    EXPECT_LE(perturbed.tank.water_level, scene.tank.inner_size.z());
    EXPECT_GT(perturbed.tank.glass_thickness, 0);
  }
  EXPECT_NEAR(std::sqrt(centre_error / kTrials / 3), options.camera_translation, 0.25 * options.camera_translation);
  EXPECT_NEAR(std::sqrt(angle_error / kTrials), options.camera_rotation, 0.25 * options.camera_rotation);
  EXPECT_NEAR(std::sqrt(focal_error / kTrials), options.focal_length, 0.25 * options.focal_length);
  EXPECT_NEAR(std::sqrt(level_error / kTrials), options.water_level, 0.25 * options.water_level);
  options.seed = 4;
  const Scene a = PerturbScene(scene, options), b = PerturbScene(scene, options);
  EXPECT_EQ(a.cameras[1].pinhole.cx(), b.cameras[1].pinhole.cx());
  EXPECT_NE(a.cameras[0].pinhole.cx() - scene.cameras[0].pinhole.cx(),
            a.cameras[1].pinhole.cx() - scene.cameras[1].pinhole.cx());
}

}  // namespace
}  // namespace fishmocap
