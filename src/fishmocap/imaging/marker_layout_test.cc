#include "fishmocap/imaging/marker_layout.h"

#include <set>

#include <gtest/gtest.h>

#include "fishmocap/imaging/calibration_targets.h"
#include "fishmocap/synth/dataset_presets.h"

namespace fishmocap {
namespace {

TEST(MarkerLayout, Nominal) {
  // Each marker is a square of the marker size on the outer face its id names
  // (docs/calibration.md), facing out of the tank, within that face.
  Tank tank;
  tank.inner_size = Eigen::Vector3d(0.26, 0.18, 0.17);
  tank.glass_thickness = 0.004;
  const double size = 0.02, t = tank.glass_thickness;
  const MarkerLayout layout = DefaultMarkerLayout(tank, size);
  ASSERT_EQ(layout.markers.size(), 20u);
  const Eigen::Vector3d low(-t, -t, -t), high = tank.inner_size + Eigen::Vector3d(t, t, 0);
  std::set<int> ids;
  for (const TankMarker& marker : layout.markers) {
    ids.insert(marker.id);
    EXPECT_EQ(layout.Find(marker.id), &marker);
    const std::array<Eigen::Vector3d, 4>& c = marker.corners;
    const Eigen::Vector3d right = c[1] - c[0], down = c[3] - c[0];
    EXPECT_NEAR(right.norm(), size, 1e-12) << marker.id;
    EXPECT_NEAR(down.norm(), size, 1e-12) << marker.id;
    EXPECT_NEAR(right.dot(down), 0.0, 1e-12) << marker.id;
    EXPECT_LT((c[2] - (c[0] + right + down)).norm(), 1e-12) << marker.id;
    // A viewer facing the print sees right × down pointing away from them.
    const Eigen::Vector3d outward = down.cross(right).normalized();
    const int face = marker.id / 4;  // front, back, left, right, top
    const Eigen::Vector3d kOutward[] = {-Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitX(),
                                        Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ()};
    EXPECT_LT((outward - kOutward[face]).norm(), 1e-12) << marker.id;
    // The face's plane: the coordinate along its normal and its value.
    const int kAxis[] = {1, 1, 0, 0, 2};
    const double kValue[] = {-t, high.y(), -t, high.x(), tank.inner_size.z()};
    for (const Eigen::Vector3d& corner : c) {
      EXPECT_DOUBLE_EQ(corner[kAxis[face]], kValue[face]) << marker.id;
      if (face == 4) {
        // Tabs stand out left and right of the tank, within its depth.
        EXPECT_TRUE(corner.x() < low.x() || corner.x() > high.x()) << marker.id;
        EXPECT_TRUE(corner.y() >= low.y() - 1e-12 && corner.y() <= high.y() + 1e-12) << marker.id;
      } else {
        EXPECT_TRUE((corner.array() >= low.array() - 1e-12).all() && (corner.array() <= high.array() + 1e-12).all())
            << marker.id;
      }
    }
  }
  EXPECT_EQ(ids.size(), 20u);
  EXPECT_EQ(*ids.begin(), 0);
  EXPECT_EQ(*ids.rbegin(), 19);
  EXPECT_EQ(layout.Find(20), nullptr);
}

TEST(MarkerLayout, MarkerSheetHoldsDetectableMarkers) {
  const Scene scene = PresetScene(FindDatasetPreset("paper-dataset-1"));
  const MarkerLayout layout = DefaultMarkerLayout(scene.tank, 0.02);
  const Image8 sheet = DrawMarkerSheet(layout, 150);
  std::vector<int> ids;
  for (const MarkerDetection& marker : DetectMarkers(sheet, layout.dictionary)) ids.push_back(marker.id);
  EXPECT_EQ(ids.size(), layout.markers.size());
}

}  // namespace
}  // namespace fishmocap
