// The C++ extension of the Python package fishmocap (docs/python.md):
// scenes, batch projection, model posing and track runs over the library
// itself. The package's __init__.py wraps these in the public API; this file
// keeps to conversions between numpy arrays and the library's types.
//
// Units are the library's: metres, radians, pixels. fishmocap::Error becomes
// fishmocap.Error (a RuntimeError) with the same one-line message that the
// command line prints after "fishmocap: error: ".
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/model/gltf_io.h"
#include "fishmocap/model/model_info.h"
#include "fishmocap/pipeline/track_run.h"
#include "fishmocap/pipeline/track_settings.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/track/track_status.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace py = pybind11;

namespace fishmocap {
namespace {

using PointArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// The rows of an N×3 array as points; throws naming `what` for another shape.
const Eigen::Vector3d* PointRows(const PointArray& points, const char* what, int* count) {
  if (points.ndim() != 2 || points.shape(1) != 3) {
    std::string shape;
    for (py::ssize_t d = 0; d < points.ndim(); ++d) shape += (d ? ", " : "") + std::to_string(points.shape(d));
    FISHMOCAP_THROW(what << ": expected an N×3 array, got shape (" << shape << ")");
  }
  *count = int(points.shape(0));
  // Eigen::Vector3d is three packed doubles without alignment needs.
  return reinterpret_cast<const Eigen::Vector3d*>(points.data());
}

// An N×3 numpy array of points.
py::array_t<double> ToArray(const std::vector<Eigen::Vector3d>& points) {
  py::array_t<double> array({py::ssize_t(points.size()), py::ssize_t(3)});
  auto rows = array.mutable_unchecked<2>();
  for (size_t i = 0; i < points.size(); ++i) {
    for (int k = 0; k < 3; ++k) rows(py::ssize_t(i), k) = points[i](k);
  }
  return array;
}

// One batch projection of an N×3 array of points through a camera of a scene,
// into numpy arrays made with the GIL held (the constructor).
class Batch {
 public:
  Batch(const Scene& scene, const std::string& camera_name, const PointArray& points, const std::string& refraction)
      : method_(ParseRefractionMethod(refraction)),
        camera_(scene.MakeRefractiveCamera(scene.CameraIndex(camera_name))),
        points_(PointRows(points, "points", &count_)),
        pixels_({py::ssize_t(count_), py::ssize_t(2)}),
        status_(py::ssize_t{count_}),
        visibility_(static_cast<size_t>(count_)) {
    // The kernel writes Eigen::Vector2d, two packed doubles, straight into the
    // numpy array when its data is aligned for them (malloc's is); otherwise
    // into a buffer that Run copies.
    if (reinterpret_cast<std::uintptr_t>(pixels_.mutable_data()) % alignof(Eigen::Vector2d) != 0) {
      unaligned_pixels_.resize(static_cast<size_t>(count_));
    }
  }

  // RefractiveCamera::ProjectPoints over all the points, nothing else (the
  // figure bench/python_project.py times); call without the GIL.
  void Run() {
    Eigen::Vector2d* pixels = unaligned_pixels_.empty() && count_ > 0
                                  ? reinterpret_cast<Eigen::Vector2d*>(pixels_.mutable_data())
                                  : unaligned_pixels_.data();
    camera_.ProjectPoints(points_, count_, method_, pixels, visibility_.data());
  }

  // Pixels (N×2, NaN where not visible) and Visibility codes (N, uint8) of the last Run.
  py::tuple Results() {
    if (!unaligned_pixels_.empty()) {
      std::memcpy(pixels_.mutable_data(), unaligned_pixels_.data(), sizeof(Eigen::Vector2d) * size_t(count_));
    }
    uint8_t* status = status_.mutable_data();
    for (int i = 0; i < count_; ++i) status[i] = uint8_t(visibility_[size_t(i)]);
    return py::make_tuple(pixels_, status_);
  }

 private:
  RefractionMethod method_;
  RefractiveCamera camera_;
  int count_ = 0;
  const Eigen::Vector3d* points_;
  py::array_t<double> pixels_;
  py::array_t<uint8_t> status_;
  std::vector<Visibility> visibility_;
  std::vector<Eigen::Vector2d> unaligned_pixels_;
};

// Pixels and Visibility codes of points through one camera, from the SIMD
// batch kernel (Batch::Results).
py::tuple Project(const Scene& scene, const std::string& camera_name, const PointArray& points,
                  const std::string& refraction) {
  Batch batch(scene, camera_name, points, refraction);
  {
    py::gil_scoped_release release;
    batch.Run();
  }
  return batch.Results();
}

// Seconds of the fastest of `repeats` calls of RefractiveCamera::ProjectPoints
// on these points, timed in C++ without any conversion (bench/python_project.py).
double TimeProjectPoints(const Scene& scene, const std::string& camera_name, const PointArray& points,
                         const std::string& refraction, int repeats) {
  FISHMOCAP_REQUIRE(repeats >= 1) << "repeats must be >= 1";
  Batch batch(scene, camera_name, points, refraction);
  py::gil_scoped_release release;
  double best = 1e300;
  for (int r = 0; r < repeats; ++r) {
    const auto start = std::chrono::steady_clock::now();
    batch.Run();
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  return best;
}

// A model and its rigs, one per (lateral, dorso-ventral) bend count, built
// when a pose first asks for it.
class Model {
 public:
  explicit Model(FishModel model) : model_(std::move(model)) { model_.Check(); }

  const FishModel& model() const { return model_; }

  const FishRig& Rig(const FishPose& pose) {
    const std::pair<int, int> key(int(pose.bend.size()), int(pose.dorsoventral.size()));
    std::unique_ptr<FishRig>& rig = rigs_[key];
    if (!rig) {
      RigOptions options;
      options.num_bend = key.first;
      options.num_dorsoventral = key.second;
      rig = std::make_unique<FishRig>(model_, options);
    }
    return *rig;
  }

  // Joints that the bend values act on: the chain below the root.
  int NumBendableJoints() {
    const FishRig rig(model_, RigOptions{0, 0, ""});
    return int(rig.chain().size()) - 1;
  }

 private:
  FishModel model_;
  std::map<std::pair<int, int>, std::unique_ptr<FishRig>> rigs_;
};

// RunTrack into `output` with TrackOptions' and TrackSettings' defaults,
// changed by `values`: TrackSettings and TrackOptions fields keyed by the
// Python keyword of their flag (fishmocap.track; "--bend-prior" is
// "bend_prior"), in the flag's units. `progress`: None or a callable (pass,
// done, total), called with the GIL held.
void Track(const std::filesystem::path& scene, const std::string& model, const std::string& model_forward,
           const std::string& model_up, const std::vector<std::tuple<std::string, std::string, std::string>>& views,
           const py::dict& values, const std::filesystem::path& output, const py::object& progress) {
  TrackOptions options;
  options.inputs.scene = scene;
  options.inputs.model = model;
  options.inputs.model_forward = model_forward;
  options.inputs.model_up = model_up;
  for (const auto& [kind, camera, path] : views) {
    FISHMOCAP_REQUIRE(kind == "masks" || kind == "video" || kind == "images")
        << "inputs['" << camera << "']: unknown kind '" << kind << "' (masks, video or images)";
    auto& list = kind == "masks"   ? options.inputs.masks
                 : kind == "video" ? options.inputs.videos
                                   : options.inputs.images;
    list.emplace_back(camera, path);
  }
  TrackSettings settings;
  const std::map<std::string, std::string*> words = {{"refraction", &settings.refraction},
                                                     {"method", &settings.method},
                                                     {"loss", &settings.loss},
                                                     {"size_uncertainty", &settings.size_uncertainty},
                                                     {"bend_params", &settings.bend_params},
                                                     {"background", &settings.background},
                                                     {"colour", &settings.colour},
                                                     {"frames", &settings.frames},
                                                     {"depth_prior", &settings.depth_prior}};
  const std::map<std::string, double*> degrees = {{"init_step", &settings.init_step_deg},
                                                  {"bend_prior", &settings.bend_prior_deg},
                                                  {"pitch_prior", &settings.pitch_prior_deg}};
  const std::map<std::string, int*> integers = {{"fish", &options.shoal.num_fish},
                                                {"estimate_size", &options.fish_model.estimate_size},
                                                {"estimate_shape", &options.fish_model.estimate_shape},
                                                {"empty_frames", &options.segmentation.empty_leading_frames},
                                                {"full_frame_every", &options.segmentation.segmenter.full_frame_every},
                                                {"init_candidates", &options.tracking.fish.init_candidates},
                                                {"threads", &options.tracking.fish.init_database.num_threads}};
  const std::map<std::string, double*> reals = {{"model_scale", &options.fish_model.model_scale},
                                                {"fps", &options.inputs.frame_rate},
                                                {"threshold", &options.segmentation.segmenter.threshold},
                                                {"loss_scale", &options.fit.comparator.loss_scale_px},
                                                {"symmetric", &options.fit.comparator.symmetric_weight}};
  const std::map<std::string, std::filesystem::path*> paths = {
      {"write_masks", &options.outputs.write_masks},
      {"overlay", &options.outputs.overlay},
      {"init_cache", &options.tracking.fish.init_database_cache}};
  for (const auto& [key, value] : values) {
    const std::string name = py::cast<std::string>(key);
    if (words.count(name)) {
      *words.at(name) = py::cast<std::string>(value);
    } else if (degrees.count(name)) {
      *degrees.at(name) = py::cast<double>(value);
    } else if (integers.count(name)) {
      *integers.at(name) = py::cast<int>(value);
    } else if (reals.count(name)) {
      *reals.at(name) = py::cast<double>(value);
    } else if (paths.count(name)) {
      *paths.at(name) = py::cast<std::filesystem::path>(value);
    } else if (name == "optional_groups") {
      settings.optional_groups = py::cast<std::vector<std::string>>(value);
    } else if (name == "no_init_cache") {
      settings.no_init_cache = py::cast<bool>(value);
    } else if (name == "smooth") {
      options.tracking.smooth = py::cast<std::optional<bool>>(value);
    } else if (name == "groups") {
      options.fit.groups = py::cast<std::vector<std::string>>(value);
    } else if (name == "offset") {
      options.inputs.offsets = py::cast<std::map<std::string, int>>(value);
    } else if (name == "quiet") {
      options.outputs.quiet = py::cast<bool>(value);
    } else {
      FISHMOCAP_THROW("track: unknown option '" << name << "'");
    }
  }
  settings.Apply(&options);
  if (!progress.is_none()) {
    options.outputs.progress = [progress](const std::string& pass, int done, int total) {
      py::gil_scoped_acquire acquire;
      progress(pass, done, total);
    };
  }
  py::gil_scoped_release release;
  RunTrack(options, output);
}

// The defaults of the settings and options that Track takes, by keyword.
py::dict TrackDefaults() {
  const TrackSettings settings;
  const TrackOptions options;
  py::dict defaults;
  defaults["refraction"] = settings.refraction;
  defaults["method"] = settings.method;
  defaults["loss"] = settings.loss;
  defaults["size_uncertainty"] = settings.size_uncertainty;
  defaults["bend_params"] = kDefaultBendCount;
  defaults["background"] = settings.background;
  defaults["colour"] = settings.colour;
  defaults["optional_groups"] = settings.optional_groups;
  defaults["init_step"] = settings.init_step_deg;
  defaults["bend_prior"] = settings.bend_prior_deg;
  defaults["pitch_prior"] = settings.pitch_prior_deg;
  defaults["fish"] = options.shoal.num_fish;
  defaults["estimate_size"] = options.fish_model.estimate_size;
  defaults["estimate_shape"] = options.fish_model.estimate_shape;
  defaults["empty_frames"] = options.segmentation.empty_leading_frames;
  defaults["full_frame_every"] = options.segmentation.segmenter.full_frame_every;
  defaults["init_candidates"] = options.tracking.fish.init_candidates;
  defaults["threads"] = options.tracking.fish.init_database.num_threads;
  defaults["model_scale"] = options.fish_model.model_scale;
  defaults["fps"] = options.inputs.frame_rate;
  defaults["threshold"] = options.segmentation.segmenter.threshold;
  defaults["loss_scale"] = options.fit.comparator.loss_scale_px;
  defaults["symmetric"] = options.fit.comparator.symmetric_weight;
  return defaults;
}

}  // namespace
}  // namespace fishmocap

PYBIND11_MODULE(_fishmocap, m) {
  using namespace fishmocap;
  m.doc() = "C++ core of the fishmocap package (docs/python.md)";
  py::register_exception<Error>(m, "Error", PyExc_RuntimeError);

  py::class_<SceneCamera>(m, "Camera", "A calibrated camera of a scene (OpenCV conventions, metres)")
      .def_readonly("name", &SceneCamera::name)
      .def_property_readonly("width", [](const SceneCamera& c) { return c.pinhole.width(); })
      .def_property_readonly("height", [](const SceneCamera& c) { return c.pinhole.height(); })
      .def_property_readonly("K",
                             [](const SceneCamera& c) {
                               Eigen::Matrix3d k;
                               k << c.pinhole.fx(), 0, c.pinhole.cx(), 0, c.pinhole.fy(), c.pinhole.cy(), 0, 0, 1;
                               return k;
                             })
      .def_property_readonly("distortion",
                             [](const SceneCamera& c) {
                               const auto& d = c.pinhole.distortion();
                               return std::vector<double>(d.begin(), d.end());
                             })
      .def_property_readonly(
          "R", [](const SceneCamera& c) { return Eigen::Matrix3d(c.cam_from_world.rotation.toRotationMatrix()); })
      .def_property_readonly("t", [](const SceneCamera& c) { return Eigen::Vector3d(c.cam_from_world.translation); })
      .def_property_readonly("view_through", [](const SceneCamera& c) { return ViewThroughName(c.view_through); })
      .def("__repr__", [](const SceneCamera& c) { return "<fishmocap.Camera '" + c.name + "'>"; });

  py::class_<Scene>(m, "Scene", py::dynamic_attr(), "Tank and cameras of a fishmocap-scene/1 file")
      .def_static(
          "load",
          [](const std::filesystem::path& path) {
            py::object scene = py::cast(ReadScene(path));
            scene.attr("path") = path;  // the file, for track()
            return scene;
          },
          py::arg("path"), "Reads and validates a scene file (raises fishmocap.Error); .path is the file")
      .def("check", &DescribeScene, "The summary that `fishmocap scene check` prints")
      .def_readonly("cameras", &Scene::cameras)
      .def_property_readonly("camera_names",
                             [](const Scene& s) {
                               std::vector<std::string> names;
                               for (const SceneCamera& c : s.cameras) names.push_back(c.name);
                               return names;
                             })
      .def_property_readonly("water_volume", [](const Scene& s) {
        const Eigen::AlignedBox3d box = s.tank.WaterVolume();
        return std::make_pair(Eigen::Vector3d(box.min()), Eigen::Vector3d(box.max()));
      });

  m.def("_project", &Project, py::arg("scene"), py::arg("camera"), py::arg("points"), py::arg("refraction"));
  m.def("_time_project_points", &TimeProjectPoints, py::arg("scene"), py::arg("camera"), py::arg("points"),
        py::arg("refraction"), py::arg("repeats"));
  m.def("_track_status_names", [] {
    std::vector<std::string> names;
    for (const TrackStatus status : kTrackStatuses) names.emplace_back(TrackStatusName(status));
    return names;
  });
  m.def("_visibility_names", [] {
    std::vector<std::string> names;
    for (int v = 0; v <= int(Visibility::kOutsideImage); ++v) names.push_back(VisibilityName(Visibility(v)));
    return names;
  });

  py::class_<FishPose>(m, "Pose", "A fish pose: world frame, metres and radians (docs/conventions.md)")
      .def(py::init<>())
      .def_readwrite("root_position", &FishPose::root_position)
      .def_readwrite("yaw", &FishPose::yaw)
      .def_readwrite("pitch", &FishPose::pitch)
      .def_readwrite("roll", &FishPose::roll)
      .def_readwrite("bend", &FishPose::bend)
      .def_readwrite("dorsoventral", &FishPose::dorsoventral)
      .def_readwrite("scale", &FishPose::scale);

  py::class_<Model>(m, "_Model")
      .def(py::init([](const std::string& model, const std::string& forward, const std::string& up) {
             GltfReadOptions read;
             read.axes.forward = forward;
             read.axes.up = up;
             return Model(LoadModel(model, read));
           }),
           py::arg("model"), py::arg("forward"), py::arg("up"))
      .def_property_readonly("name", [](const Model& m) { return m.model().name; })
      .def_property_readonly("joint_names",
                             [](const Model& m) {
                               std::vector<std::string> names;
                               for (const Joint& joint : m.model().joints) names.push_back(joint.name);
                               return names;
                             })
      .def_property_readonly("group_names",
                             [](const Model& m) {
                               std::vector<std::string> names;
                               for (const MeshGroup& group : m.model().groups) names.push_back(group.name);
                               return names;
                             })
      .def_property_readonly("num_bendable_joints", &Model::NumBendableJoints)
      .def("joints", [](Model& m, const FishPose& pose) { return ToArray(m.Rig(pose).JointPositions(pose)); })
      .def("vertices", [](Model& m, const FishPose& pose) {
        std::vector<Eigen::Vector3d> positions;
        m.Rig(pose).PoseVertices(pose, &positions);
        return ToArray(positions);
      });

  m.def("_track", &Track, py::arg("scene"), py::arg("model"), py::arg("model_forward"), py::arg("model_up"),
        py::arg("views"), py::arg("values"), py::arg("output"), py::arg("progress"));
  m.def("_track_defaults", &TrackDefaults);
  m.def(
      "set_log_level",
      [](const std::string& level) {
        const std::map<std::string, LogLevel> levels = {{"debug", LogLevel::kDebug},
                                                        {"info", LogLevel::kInfo},
                                                        {"warning", LogLevel::kWarning},
                                                        {"error", LogLevel::kError},
                                                        {"off", LogLevel::kOff}};
        const auto found = levels.find(level);
        FISHMOCAP_REQUIRE(found != levels.end())
            << "log level '" << level << "': expected debug, info, warning, error or off";
        SetLogLevel(found->second);
      },
      py::arg("level"), "The level of the library's log lines on stderr (default info; the CLI's -q is error)");
}
