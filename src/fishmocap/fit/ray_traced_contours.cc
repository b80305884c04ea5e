#include "fishmocap/fit/ray_traced_contours.h"

#include "fishmocap/imaging/observed_contour.h"
#include "fishmocap/synth/mask_renderer.h"

namespace fishmocap {

std::vector<std::vector<Eigen::Vector2d>> RayTracedContours(const Scene& scene, const FishModel& model,
                                                            const FishRig& rig, const FishPose& pose) {
  TriangleMesh mesh;
  rig.PoseVertices(pose, &mesh.vertices);
  for (const MeshGroup& group : model.groups) {
    if (!group.enabled) continue;
    mesh.triangles.insert(mesh.triangles.end(), group.triangles.begin(), group.triangles.end());
  }
  MeshIntersector intersector;
  intersector.SetMeshes({mesh});
  const TankMedia media(scene.tank);
  std::vector<std::vector<Eigen::Vector2d>> contours;
  for (const SceneCamera& camera : scene.cameras) {
    const RenderedMasks masks = RenderMasks(media, camera, intersector, MaskRenderOptions{});
    std::vector<uint8_t> binary(masks.fish_id.size());
    for (size_t i = 0; i < binary.size(); ++i) binary[i] = masks.fish_id[i] != 0 ? 255 : 0;
    contours.push_back(AllContourPoints(ExtractObservedContours(binary.data(), masks.width, masks.height)));
  }
  return contours;
}

std::vector<ViewObservation> MakeViews(const std::vector<RefractiveCamera>& cameras,
                                       const std::vector<std::vector<Eigen::Vector2d>>& observed) {
  std::vector<ViewObservation> views;
  for (size_t c = 0; c < cameras.size(); ++c) views.push_back({&cameras[c], observed[c]});
  return views;
}

}  // namespace fishmocap
