// The drawn scene check against a ray-traced image
// (synth/calibration_renderer.h: backward ray tracing, independent of the
// refractive projection that DrawSceneCheck uses).
#include "fishmocap/imaging/scene_check.h"

#include <cstdlib>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fishmocap/synth/calibration_renderer.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/tank_tracer.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

// Row of the strongest vertical intensity step in a column, near `row`.
int StrongestStepRow(const Image8& image, int column, int row, int radius) {
  int best_row = row;
  int best = -1;
  for (int v = row - radius; v <= row + radius; ++v) {
    const int step = std::abs(image.At(column, v + 1) - image.At(column, v - 1));
    if (step > best) {
      best = step;
      best_row = v;
    }
  }
  return best_row;
}

TEST(SceneCheck, CheckDrawingMatchesTheRayTracedWaterLine) {
  const Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1-small"));
  const int front = scene.CameraIndex("front");
  CalibrationRenderOptions options;
  options.num_threads = 2;
  const Image8 photo = RenderCalibrationImage(TankMedia(scene.tank), scene.cameras[front], {}, {}, options);
  const Image8 drawn = DrawSceneCheck(scene, front, photo);
  ASSERT_EQ(drawn.channels, 3);
  // The topmost cyan line (0, 230, 255) in the middle column, the water line
  // on the front window, lies on the ray-traced edge between the water and
  // the air above it.
  const int column = photo.width / 2;
  std::vector<int> cyan_rows;
  for (int v = 0; v < drawn.height; ++v) {
    const bool cyan = drawn.At(column, v, 0) < 80 && drawn.At(column, v, 1) > 150 && drawn.At(column, v, 2) > 180;
    if (cyan && (cyan_rows.empty() || cyan_rows.back() == v - 1)) cyan_rows.push_back(v);
    if (!cyan && !cyan_rows.empty()) break;
  }
  ASSERT_FALSE(cyan_rows.empty());
  const double line_row = 0.5 * (cyan_rows.front() + cyan_rows.back());
  const int edge_row = StrongestStepRow(photo, column, static_cast<int>(line_row), 10);
  EXPECT_NEAR(line_row, edge_row, 1.5);
}

TEST(SceneCheck, ImageOfAnotherSizeIsRejected) {
  const Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1-small"));
  try {
    DrawSceneCheck(scene, 0, Image8(10, 10, 1));
    ADD_FAILURE() << "no error";
  } catch (const Error& error) {
    EXPECT_THAT(error.what(), ::testing::HasSubstr("the image is 10x10 but camera 'front' is 640x360"));
  }
}

}  // namespace
}  // namespace fishmocap
