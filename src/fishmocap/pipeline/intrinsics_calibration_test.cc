// The intrinsics run against the ground truth of ray-traced board images
// (synth/calibration_renderer.h); the whole chain at 1920×1080 is
// Calibration.Nominal (calibration_refinement_test.cc).
#include "fishmocap/pipeline/intrinsics_calibration.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fishmocap/pipeline/calibration_test_data.h"

namespace fishmocap {
namespace {

using ::testing::AllOf;
using ::testing::AnyOf;
using ::testing::HasSubstr;
using testing::ErrorOf;
using testing::SmallCalibrationDataset;

IntrinsicsCalibrationOptions ThreeViewOptions(const BoardSpec& board) {
  IntrinsicsCalibrationOptions options;
  options.board = board;
  options.min_views = 3;
  options.min_corners = 8;
  return options;
}

TEST(IntrinsicsCalibration, SmallImagesCalibrate) {
  // The bad-input tests below change one thing of this working set-up.
  const SmallCalibrationDataset dataset;
  const IntrinsicsCalibration intrinsics =
      CalibrateIntrinsicsFromImages(dataset.IntrinsicsImages(), ThreeViewOptions(dataset.data.options.air_board));
  EXPECT_LT(std::abs(intrinsics.estimate.camera.fx() / dataset.data.truth.cameras[0].pinhole.fx() - 1), 0.01);
}

TEST(IntrinsicsCalibration, BlurredBoardImagesAreRejected) {
  // Full resolution: the markers stay readable under a blur that softens the corners.
  const SmallCalibrationDataset dataset(/*blur_sigma=*/3.0, "paper-dataset-1");
  const std::string message = ErrorOf([&] {
    CalibrateIntrinsicsFromImages(dataset.IntrinsicsImages(), ThreeViewOptions(dataset.data.options.air_board));
  });
  EXPECT_THAT(message, AllOf(HasSubstr("too few views"), HasSubstr("view_00.png: blurred (sharpness")));
  EXPECT_EQ(message.find('\n'), std::string::npos);
}

TEST(IntrinsicsCalibration, WrongBoardDescriptionIsReported) {
  const SmallCalibrationDataset dataset;
  BoardSpec wrong_dictionary = dataset.data.options.air_board;
  wrong_dictionary.dictionary = "DICT_6X6_250";
  EXPECT_THAT(ErrorOf([&] { CalibrateIntrinsicsFromImages(dataset.IntrinsicsImages(), ThreeViewOptions(wrong_dictionary)); }),
              HasSubstr("view_01.png: board not found (charuco:9x6:0.03:0.022:DICT_6X6_250)"));
  BoardSpec wrong_squares = dataset.data.options.air_board;
  wrong_squares.squares_x = 7;
  wrong_squares.squares_y = 5;
  EXPECT_THAT(ErrorOf([&] { CalibrateIntrinsicsFromImages(dataset.IntrinsicsImages(), ThreeViewOptions(wrong_squares)); }),
              AnyOf(HasSubstr("match the printed board"), HasSubstr("too few views")));
}

TEST(IntrinsicsCalibration, TooFewViewsAreReported) {
  const SmallCalibrationDataset dataset;
  IntrinsicsCalibrationOptions options = ThreeViewOptions(dataset.data.options.air_board);
  options.min_views = 5;
  EXPECT_THAT(ErrorOf([&] { CalibrateIntrinsicsFromImages(dataset.IntrinsicsImages(), options); }),
              HasSubstr("too few views: 3 of 3 board images are usable, need 5"));
}

}  // namespace
}  // namespace fishmocap
