#include "fishmocap/pipeline/render_contour.h"

#include <cmath>
#include <sstream>

#include "fishmocap/imaging/draw.h"
#include "fishmocap/imaging/image_io.h"
#include "fishmocap/model/model_info.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/silhouette/model_contour.h"
#include "fishmocap/synth/mask_renderer.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"

namespace fishmocap {

FishPose ParsePose(const std::string& text) {
  FishPose pose;
  std::vector<std::pair<int, double>> bends;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) {
    if (item.empty()) continue;
    const size_t equals = item.find('=');
    if (equals == std::string::npos) FISHMOCAP_THROW("--pose: '" << item << "' is not key=value");
    const std::string key = item.substr(0, equals);
    double value = 0.0;
    try {
      size_t used = 0;
      value = std::stod(item.substr(equals + 1), &used);
      if (used != item.size() - equals - 1) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      FISHMOCAP_THROW("--pose: " << key << ": '" << item.substr(equals + 1) << "' is not a number");
    }
    if (key == "x" || key == "y" || key == "z") {
      pose.root_position(key[0] - 'x') = value;
    } else if (key == "yaw") {
      pose.yaw = Radians(value);
    } else if (key == "pitch") {
      pose.pitch = Radians(value);
    } else if (key == "roll") {
      pose.roll = Radians(value);
    } else if (key == "bend") {
      bends.emplace_back(0, Radians(value));
    } else if (key.rfind("bend_", 0) == 0 && key.size() > 5 && key.find_first_not_of("0123456789", 5) == std::string::npos) {
      bends.emplace_back(std::stoi(key.substr(5)), Radians(value));
    } else if (key == "scale") {
      pose.scale.setConstant(value);
    } else if (key == "scale_x" || key == "scale_y" || key == "scale_z") {
      pose.scale(key[6] - 'x') = value;
    } else {
      FISHMOCAP_THROW("--pose: unknown key '" << key
                                             << "' (x, y, z, yaw, pitch, roll, bend, bend_K, scale, scale_x/y/z)");
    }
  }
  int num_bend = bends.empty() ? 1 : 0;
  for (const auto& [index, angle] : bends) num_bend = std::max(num_bend, index + 1);
  pose.bend.assign(num_bend, 0.0);
  for (const auto& [index, angle] : bends) pose.bend[index] = angle;
  return pose;
}

int RenderContour(const RenderContourOptions& options, const std::filesystem::path& output) {
  const Scene scene = ReadScene(options.scene);
  const int index = scene.CameraIndex(options.camera);
  const RefractiveCamera camera = scene.MakeRefractiveCamera(index);
  GltfReadOptions read;
  read.axes.forward = options.model_forward;
  read.axes.up = options.model_up;
  const FishModel model = LoadModel(options.model, read);
  const FishPose pose = ParsePose(options.pose);
  RigOptions rig_options;
  rig_options.num_bend = static_cast<int>(pose.bend.size());
  const FishRig rig(model, rig_options);
  std::vector<Eigen::Vector3d> vertices;
  rig.PoseVertices(pose, &vertices);
  const ContourExtractor extractor(model);
  ContourOptions contour_options;
  contour_options.refraction = ParseRefractionMethod(options.refraction);
  ContourWorkspace workspace;
  ModelContour contour;
  extractor.Extract(camera, vertices, contour_options, &workspace, &contour);

  const PinholeCamera& pinhole = scene.cameras[index].pinhole;
  Image8 image = options.background.empty() ? Image8(pinhole.width(), pinhole.height(), 3, 0)
                                            : ReadImage(options.background, 3);
  if (image.width != pinhole.width() || image.height != pinhole.height()) {
    FISHMOCAP_THROW(options.background.string() << ": the image is " << image.width << "x" << image.height
                                                << ", camera '" << options.camera << "' is " << pinhole.width() << "x"
                                                << pinhole.height());
  }
  if (options.fill) {
    TriangleMesh mesh{vertices, {}};
    for (const MeshGroup& group : model.groups) {
      if (group.enabled) mesh.triangles.insert(mesh.triangles.end(), group.triangles.begin(), group.triangles.end());
    }
    MeshIntersector intersector;
    intersector.SetMeshes({mesh});
    MaskRenderOptions render;
    render.supersampling = 4;
    const RenderedMasks masks = RenderMasks(TankMedia(scene.tank), scene.cameras[index], intersector, render);
    TintCoverage(masks.coverage, {60, 120, 255}, 0.6, &image);
  }
  for (const ContourPolyline& line : contour.polylines) {
    std::vector<Eigen::Vector2d> points;
    for (int s = line.begin; s < line.end; ++s) points.push_back(contour.samples[s].pixel);
    DrawPolyline(points, line.closed, {40, 255, 80}, 1.0, &image);
  }
  WriteImage(output, image);
  return static_cast<int>(contour.samples.size());
}

}  // namespace fishmocap
