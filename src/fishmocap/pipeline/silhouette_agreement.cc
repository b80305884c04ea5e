#include "fishmocap/pipeline/silhouette_agreement.h"

#include <algorithm>
#include <map>
#include <string>

#include "fishmocap/imaging/image_io.h"
#include "fishmocap/io/result_folder.h"
#include "fishmocap/io/results_csv.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/model/model_info.h"
#include "fishmocap/pipeline/synth_dataset.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/synth/mask_renderer.h"
#include "fishmocap/synth/mesh_intersector.h"
#include "fishmocap/synth/tank_tracer.h"
#include "fishmocap/track/track_status.h"
#include "fishmocap/util/check.h"

namespace fishmocap {

SilhouetteAgreement MeasureSilhouetteAgreement(const std::filesystem::path& dataset,
                                               const std::filesystem::path& result, const FishModel& model,
                                               int max_frames) {
  FISHMOCAP_CHECK_GE(max_frames, 1) << "silhouettes: max_frames must be >= 1";
  const Scene scene = ReadScene(dataset / "scene.json");
  std::map<int, std::vector<std::pair<int, FishPose>>> poses;  // trusted rows (fish, pose) by frame
  int num_bend = -1;
  for (const FishFrameParams& row : ReadParamsCsv(result / "params.csv")) {
    if (!HasTrustedPose(row.status)) continue;
    poses[row.frame].emplace_back(row.fish, row.pose);
    num_bend = int(row.pose.bend.size());
  }
  SilhouetteAgreement agreement;
  if (poses.empty()) return agreement;
  RigOptions rig_options;
  rig_options.num_bend = num_bend;
  const FishRig rig(model, rig_options);
  std::map<int, FishRig> own_rigs;
  for (const auto& [frame, rows] : poses) {
    for (const auto& [fish, pose] : rows) {
      const std::optional<std::filesystem::path> own =
          own_rigs.count(fish) ? std::nullopt : FindFishModel(result, fish);
      if (!own) continue;
      const FishModel own_model = LoadModel(own->string());
      FISHMOCAP_CHECK(own_model.vertices.size() == model.vertices.size())
          << own->string() << ": fish " << fish << "'s own model has other vertices than the model";
      own_rigs.emplace(fish, FishRig(own_model, rig_options));
    }
  }
  std::vector<Eigen::Vector3i> triangles;
  for (const MeshGroup& group : model.groups) {
    if (group.enabled) triangles.insert(triangles.end(), group.triangles.begin(), group.triangles.end());
  }
  const TankMedia media(scene.tank);
  std::vector<int> frames;
  for (const auto& [frame, rows] : poses) frames.push_back(frame);
  const int count = std::min(max_frames, int(frames.size()));
  for (int i = 0; i < count; ++i) {
    const int frame = frames[size_t(i * int(frames.size()) / count)];
    std::vector<TriangleMesh> meshes;
    for (const auto& [fish, pose] : poses[frame]) {
      TriangleMesh mesh;
      const auto own = own_rigs.find(fish);
      (own == own_rigs.end() ? rig : own->second).PoseVertices(pose, &mesh.vertices);
      mesh.triangles = triangles;
      meshes.push_back(std::move(mesh));
    }
    MeshIntersector intersector;
    intersector.SetMeshes(meshes);
    for (const SceneCamera& camera : scene.cameras) {
      const std::string name = DatasetFrameFileName(frame);
      const Image8 mask = ReadImage(dataset / "masks" / camera.name / name, 1);
      const RenderedMasks rendered = RenderMasks(media, camera, intersector, MaskRenderOptions());
      FISHMOCAP_CHECK(mask.width == rendered.width && mask.height == rendered.height)
          << (dataset / "masks" / camera.name / name).string() << ": not the size of camera '" << camera.name << "'";
      long both = 0, either = 0;
      for (size_t p = 0; p < mask.data.size(); ++p) {
        const bool observed = mask.data[p] > 127, fitted = rendered.fish_id[p] != 0;
        both += observed && fitted;
        either += observed || fitted;
      }
      if (either > 0) agreement.iou.push_back(double(both) / double(either));
    }
    ++agreement.frames;
  }
  return agreement;
}

}  // namespace fishmocap
