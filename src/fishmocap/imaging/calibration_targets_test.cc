#include "fishmocap/imaging/calibration_targets.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fishmocap/util/check.h"

namespace fishmocap {
namespace {

using ::testing::HasSubstr;

TEST(BoardSpec, Nominal) {
  const BoardSpec spec = ParseBoardSpec("charuco:7x5:0.04:0.03:DICT_4X4_50");
  EXPECT_EQ(spec.type, BoardType::kCharuco);
  EXPECT_EQ(spec.squares_x, 7);
  EXPECT_EQ(spec.squares_y, 5);
  EXPECT_DOUBLE_EQ(spec.square_size, 0.04);
  EXPECT_DOUBLE_EQ(spec.marker_size, 0.03);
  EXPECT_EQ(ParseBoardSpec(spec.ToString()).ToString(), spec.ToString());
  const std::vector<Eigen::Vector3d> corners = spec.CornerPoints();
  ASSERT_EQ(corners.size(), 6u * 4u);
  EXPECT_TRUE(corners[7].isApprox(Eigen::Vector3d(2 * 0.04, 2 * 0.04, 0)));  // row 1, column 1
}

TEST(BoardSpec, ErrorsSayWhatIsWrong) {
  auto message = [](const std::string& text) {
    try {
      ParseBoardSpec(text);
    } catch (const Error& error) {
      return std::string(error.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(message("charuco:7x5:0.04"), HasSubstr("5 fields needed"));
  EXPECT_THAT(message("circles:7x5:0.04"), HasSubstr("unknown type 'circles'"));
  EXPECT_THAT(message("checkerboard:7by5:0.04"), HasSubstr("squares '7by5' is not SXxSY"));
  EXPECT_THAT(message("charuco:7x5:0.04:0.05:DICT_4X4_50"), HasSubstr("marker size must lie in (0, square size)"));
  EXPECT_THAT(message("charuco:7x5:0.04:0.03:DICT_9X9"), HasSubstr("unknown ArUco dictionary 'DICT_9X9'"));
}

// On the flat print the corners lie where the squares meet: at k pixels per
// square, corner (column c, row r) is at pixel (c·k − 0.5, r·k − 0.5).
TEST(DetectBoard, FindsTheCornersOfTheFlatPrint) {
  for (const char* text : {"charuco:7x5:0.04:0.03:DICT_4X4_50", "checkerboard:7x5:0.04"}) {
    const BoardSpec spec = ParseBoardSpec(text);
    constexpr int kPixelsPerSquare = 60;
    const Image8 print = DrawBoard(spec, kPixelsPerSquare);
    // A white border so that the outer squares are found.
    Image8 image(print.width + 80, print.height + 80, 1, 255);
    for (int y = 0; y < print.height; ++y) {
      for (int x = 0; x < print.width; ++x) image.At(x + 40, y + 40) = print.At(x, y);
    }
    const BoardDetection detection = DetectBoard(image, spec);
    ASSERT_EQ(detection.pixels.size(), 24u) << text;
    const std::vector<Eigen::Vector3d> corners = spec.CornerPoints();
    for (size_t i = 0; i < detection.pixels.size(); ++i) {
      const Eigen::Vector3d& corner = corners[detection.corner_ids[i]];
      const Eigen::Vector2d expected = corner.head<2>() / spec.square_size * kPixelsPerSquare +
                                       Eigen::Vector2d::Constant(40 - 0.5);
      EXPECT_LT((detection.pixels[i] - expected).norm(), 0.1) << text << " corner " << detection.corner_ids[i];
    }
    EXPECT_GT(detection.sharpness, 0.3) << text;
  }
}

TEST(DetectMarkers, FindsDrawnMarkersWithTheirCornersInPrintOrder) {
  const Image8 marker = DrawMarker("DICT_4X4_50", 7, 120);
  Image8 image(200, 200, 1, 255);
  for (int y = 0; y < 120; ++y) {
    for (int x = 0; x < 120; ++x) image.At(x + 40, y + 40) = marker.At(x, y);
  }
  const std::vector<MarkerDetection> found = DetectMarkers(image, "DICT_4X4_50");
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].id, 7);
  // The black square spans pixels 40 … 159: its outer corners at 39.5 and 159.5.
  const Eigen::Vector2d expected[4] = {{39.5, 39.5}, {159.5, 39.5}, {159.5, 159.5}, {39.5, 159.5}};
  for (int k = 0; k < 4; ++k) EXPECT_LT((found[0].corners[k] - expected[k]).norm(), 0.6) << "corner " << k;
}

}  // namespace
}  // namespace fishmocap
