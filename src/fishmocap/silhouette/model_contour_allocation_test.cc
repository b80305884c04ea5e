// The per-call path of the contour extraction makes no heap allocation once
// its buffers have grown.
#include <gtest/gtest.h>

#include "fishmocap/model/species.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/silhouette/model_contour.h"
#include "fishmocap/testing/allocation_counter.h"

namespace fishmocap {
namespace {

// Once the workspace and the output have grown, ExtractPosed (with and
// without Jacobians) allocates nothing.
TEST(ContourExtractor, NoAllocationOnceWarm) {
  const FishModel model = MakeSpeciesModel("sailfin_molly_male");
  RigOptions rig_options;
  rig_options.num_bend = 3;
  const FishRig rig(model, rig_options);
  const ContourExtractor extractor(model);
  Scene scene;
  SceneCamera front;
  front.pinhole = PinholeCamera(1920, 1080, 1400.0, 1400.0, 959.5, 539.5);
  Eigen::Matrix3d cam_from_world_rotation;  // rows: camera axes in the world frame
  cam_from_world_rotation << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  const Eigen::Quaterniond rotation(cam_from_world_rotation);
  front.cam_from_world = Rigid3d(rotation, -(rotation * Eigen::Vector3d(0.13, -0.31, 0.085)));
  front.view_through = ViewThrough::kFront;
  scene.cameras.push_back(front);
  const RefractiveCamera camera = scene.MakeRefractiveCamera(0);
  std::vector<double> params(rig.layout().Size(), 0.0);
  params[PoseLayout::kX] = 0.13;
  params[PoseLayout::kY] = 0.09;
  params[PoseLayout::kZ] = 0.08;
  params[PoseLayout::kYaw] = 0.5;
  params[PoseLayout::kBend] = 0.3;
  for (int i = 0; i < 3; ++i) params[rig.layout().ScaleIndex() + i] = 1.0;
  ContourWorkspace workspace;
  ModelContour contour;
  for (bool jacobian : {false, true}) {
    ContourOptions options;
    options.jacobian = jacobian;
    const auto extract = [&] { extractor.ExtractPosed(rig, params, camera, options, &workspace, &contour); };
    // The first call grows the buffers (which shows that the count works).
    EXPECT_GT(testing::CountAllocations(extract), 0) << "jacobian " << jacobian;
    EXPECT_EQ(testing::CountAllocations(extract), 0) << "jacobian " << jacobian;
    EXPECT_FALSE(contour.samples.empty());
  }
}

}  // namespace
}  // namespace fishmocap
