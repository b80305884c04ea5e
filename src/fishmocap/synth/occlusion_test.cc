// paper-dataset-2's two following fish must occlude each other in one view and
// in both views at some frames (the reference's dataset 2). An occlusion in a
// view: a fish shows fewer mask pixels next to the other fish than alone.
#include <cstdio>

#include <gtest/gtest.h>

#include "fishmocap/model/species.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/synth/mask_renderer.h"

namespace fishmocap {
namespace {

int CountId(const RenderedMasks& masks, uint8_t id) {
  int count = 0;
  for (uint8_t value : masks.fish_id) count += value == id;
  return count;
}

TEST(PaperDataset2, FishOccludeEachOtherInOneAndInBothViews) {
  const DatasetPreset& preset = FindDatasetPreset("paper-dataset-2-small");
  const Scene scene = PresetScene(preset);
  const TankMedia media(scene.tank);
  const FishModel model = PresetFishModel(preset);
  RigOptions rig_options;
  rig_options.num_bend = static_cast<int>(FishRig(model).chain().size()) - 1;
  const FishRig rig(model, rig_options);
  SwimOptions swim;
  swim.interaction = preset.interaction;
  constexpr int kFrames = 1140, kStride = 12;  // 20 s, every 12th frame
  const std::vector<FishMotion> motions =
      GenerateSwimming(rig, Eigen::Vector3d::Ones(), scene.tank, 2, kFrames, swim);
  std::vector<Eigen::Vector3i> triangles;
  for (const MeshGroup& group : model.groups) triangles.insert(triangles.end(), group.triangles.begin(), group.triangles.end());
  int one_view = 0, both_views = 0, sampled = 0;
  for (int frame = 0; frame < kFrames; frame += kStride) {
    std::vector<TriangleMesh> meshes(2);
    for (int fish = 0; fish < 2; ++fish) {
      rig.PoseVertices(motions[fish].poses[frame], &meshes[fish].vertices);
      meshes[fish].triangles = triangles;
    }
    MeshIntersector together, alone[2];
    together.SetMeshes(meshes);
    alone[0].SetMeshes({meshes[0]});
    alone[1].SetMeshes({meshes[1]});
    int occluded_views = 0;
    for (const SceneCamera& camera : scene.cameras) {
      const RenderedMasks both = RenderMasks(media, camera, together, MaskRenderOptions{});
      bool occluded = false;
      for (int fish = 0; fish < 2; ++fish) {
        const int by_itself = CountId(RenderMasks(media, camera, alone[fish], MaskRenderOptions{}), 1);
        occluded = occluded || CountId(both, static_cast<uint8_t>(fish + 1)) + 2 < by_itself;
      }
      occluded_views += occluded;
    }
    one_view += occluded_views == 1;
    both_views += occluded_views == 2;
    ++sampled;
  }
  std::printf("[ figures  ] %d sampled frames: occluded in one view %d, in both views %d\n", sampled, one_view,
              both_views);
  EXPECT_GT(one_view, 0);
  EXPECT_GT(both_views, 0);
}

}  // namespace
}  // namespace fishmocap
