// The water level found in ray-traced front-window images
// (synth/calibration_renderer.h: backward ray tracing, independent of the
// refractive projection that DetectWaterLevel uses).
#include "fishmocap/imaging/water_line.h"

#include <cmath>
#include <cstdio>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fishmocap/synth/calibration_renderer.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/tank_tracer.h"
#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using ::testing::HasSubstr;

// The empty tank of `scene` as camera `index` sees it, with blur and noise.
Image8 RenderEmptyTank(const Scene& scene, int index) {
  CalibrationRenderOptions options;
  options.num_threads = 2;
  return RenderCalibrationImage(TankMedia(scene.tank), scene.cameras.at(index), {}, {}, options);
}

TEST(WaterLine, Nominal) {
  const Scene truth = PresetScene(FindDatasetPreset("paper-dataset-1-small"));
  const int front = truth.CameraIndex("front");
  const Image8 image = RenderEmptyTank(truth, front);
  for (const double guess_error : {-0.004, 0.003}) {  // metres, a user's first guess
    Scene guess = truth;
    guess.tank.water_level += guess_error;
    const double found = DetectWaterLevel(guess, front, image, "front.png");
    std::printf("guess %+.1f mm: water level error %.3f mm\n", guess_error * 1000,
                (found - truth.tank.water_level) * 1000);
    EXPECT_NEAR(found, truth.tank.water_level, 0.5e-3);
  }
}

TEST(WaterLine, OnlyAFrontWindowCameraAndAVisibleLineAreAccepted) {
  const Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1-small"));
  const int front = scene.CameraIndex("front"), top = scene.CameraIndex("top");
  const auto error_of = [&](int camera, const Image8& image) {
    try {
      DetectWaterLevel(scene, camera, image, "view.png");
    } catch (const Error& error) {
      return std::string(error.what());
    }
    return std::string("no error");
  };
  const Image8 blank(scene.cameras[front].pinhole.width(), scene.cameras[front].pinhole.height(), 1, 150);
  EXPECT_THAT(error_of(top, blank), HasSubstr("view.png: water level detection needs a camera looking through the front window"));
  EXPECT_THAT(error_of(front, blank), HasSubstr("view.png: no water line found on the front window"));
}

}  // namespace
}  // namespace fishmocap
