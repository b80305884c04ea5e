// The per-call path of the contour extraction makes no heap allocation once
// its buffers have grown. This binary replaces the global operator new to
// count allocations, so it is kept apart from the other tests (and is not
// meaningful under valgrind, which replaces operator new itself).
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "fishmocap/model/species.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/silhouette/model_contour.h"

namespace {
bool allocation_counting = false;
long allocation_count = 0;
}  // namespace

// Out of line, so that the compiler does not pair an inlined malloc() and
// free() across them (-Wmismatched-new-delete).
__attribute__((noinline)) void* operator new(std::size_t size) {
  if (allocation_counting) ++allocation_count;
  if (void* memory = std::malloc(size ? size : 1)) return memory;
  throw std::bad_alloc();
}
__attribute__((noinline)) void operator delete(void* memory) noexcept { std::free(memory); }
__attribute__((noinline)) void operator delete(void* memory, std::size_t) noexcept { std::free(memory); }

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
    // The first call grows the buffers (which shows that the count works).
    allocation_count = 0;
    allocation_counting = true;
    extractor.ExtractPosed(rig, params, camera, options, &workspace, &contour);
    allocation_counting = false;
    EXPECT_GT(allocation_count, 0) << "jacobian " << jacobian;
    allocation_count = 0;
    allocation_counting = true;
    extractor.ExtractPosed(rig, params, camera, options, &workspace, &contour);
    allocation_counting = false;
    EXPECT_EQ(allocation_count, 0) << "jacobian " << jacobian;
    EXPECT_FALSE(contour.samples.empty());
  }
}

}  // namespace
}  // namespace fishmocap
