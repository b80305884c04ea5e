// fishmocap calibrate intrinsics --board SPEC --images DIR [--rational] -o INTRINSICS.json
// fishmocap calibrate tank --tank W,D,H --glass T --water-level L --intrinsics CAM=FILE...
//                          (--markers CAM=IMAGE | --points CAM=JSON)... [--layout FILE] -o SCENE.json
// fishmocap calibrate refine --scene S --calibration REPORT --board SPEC --images CAM=DIR... -o SCENE.json
// fishmocap calibrate markers (--layout FILE | --tank W,D,H --glass T) -o SHEET.png|pdf
// fishmocap calibrate synth [--preset NAME] [--with-side-camera] -o DIR
#include <algorithm>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include "fishmocap/cli/commands.h"
#include "fishmocap/imaging/frame_source.h"
#include "fishmocap/imaging/marker_layout.h"
#include "fishmocap/io/calibration_files.h"
#include "fishmocap/pipeline/calibration_from_points.h"
#include "fishmocap/pipeline/calibration_refinement.h"
#include "fishmocap/pipeline/intrinsics_calibration.h"
#include "fishmocap/pipeline/synth_calibration.h"
#include "fishmocap/pipeline/tank_calibration.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap::cli {
namespace {

Eigen::Vector3d ParseTankSize(const std::string& text) {
  std::istringstream stream(text);
  Eigen::Vector3d size;
  char comma1 = 0, comma2 = 0;
  if (!(stream >> size.x() >> comma1 >> size.y() >> comma2 >> size.z()) || comma1 != ',' || comma2 != ',' ||
      (size.array() <= 0).any()) {
    FISHMOCAP_THROW("--tank '" << text << "': expected W,D,H, the inner size in metres (e.g. 0.26,0.18,0.17)");
  }
  return size;
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream stream(path);
  if (!stream || !(stream << text)) FISHMOCAP_THROW(path << ": cannot write");
}

Tank MakeTank(const std::string& size, double glass, double water_level, double n_glass, double n_water) {
  Tank tank;
  tank.inner_size = ParseTankSize(size);
  tank.glass_thickness = glass;
  tank.n_glass = n_glass;
  tank.n_water = n_water;
  tank.water_level = water_level;
  // The first problem, named by the flag that sets its field (ParseTankSize
  // has checked --tank).
  for (const auto& [field, what] : tank.Problems()) {
    if (field == "tank.glass_thickness") FISHMOCAP_THROW("--glass " << glass << ": " << what);
    if (field == "tank.water_level") FISHMOCAP_THROW("--water-level " << water_level << ": " << what);
    FISHMOCAP_THROW("--n-glass " << n_glass << ", --n-water " << n_water << ": " << field << ": " << what);
  }
  return tank;
}

struct IntrinsicsArgs {
  std::string board, images, output;
  bool rational = false;
  IntrinsicsCalibrationOptions options;
};

void RunIntrinsics(const IntrinsicsArgs& args, bool quiet) {
  IntrinsicsCalibrationOptions options = args.options;
  options.quiet = quiet;
  options.board = ParseBoardSpec(args.board);
  options.solver.rational_model = args.rational;
  const IntrinsicsCalibration result = CalibrateIntrinsicsFromImages(ListImageFiles(args.images), options);
  WriteIntrinsics(result, options.board, args.output);
  int used = 0;
  for (const IntrinsicsViewReport& view : result.views) {
    if (!view.rejection.empty()) continue;
    ++used;
    LogInfo("  {}: {} corners, RMS {:.3f} px", view.image, view.num_corners, view.rms_px);
  }
  const PinholeCamera& camera = result.estimate.camera;
  LogInfo("{} of {} views used, {} outlying corners dropped; RMS {:.3f} px; fx {:.2f} fy {:.2f} cx {:.2f} cy {:.2f} px",
          used, result.views.size(), result.estimate.num_outliers, result.estimate.rms_px, camera.fx(), camera.fy(),
          camera.cx(), camera.cy());
  if (!result.uncovered_regions.empty()) {
    std::string regions;
    for (const std::string& region : result.uncovered_regions) regions += (regions.empty() ? "" : ", ") + region;
    LogWarning("no board corners in the image regions: {} (add views with the board there)", regions);
  }
  LogInfo("wrote {}", args.output);
}

void AddIntrinsicsCommand(CLI::App* calibrate, CLI::App& app) {
  auto intrinsics = std::make_shared<IntrinsicsArgs>();
  CLI::App* intr = calibrate->add_subcommand("intrinsics", "One camera's intrinsics from board images");
  intr->add_option("--board", intrinsics->board,
                   "charuco:SXxSY:SQUARE:MARKER:DICT or checkerboard:SXxSY:SQUARE (metres)")
      ->required();
  intr->add_option("--images", intrinsics->images, "Folder of board images of the camera")->required();
  intr->add_flag("--rational", intrinsics->rational, "Rational distortion model (8 coefficients) instead of 5");
  intr->add_option("--min-corners", intrinsics->options.min_corners, "Reject views with fewer corners")
      ->capture_default_str();
  intr->add_option("--min-sharpness", intrinsics->options.min_sharpness, "Reject views below this corner sharpness")
      ->capture_default_str();
  intr->add_option("--min-views", intrinsics->options.min_views, "Fewer usable views is an error")
      ->capture_default_str();
  intr->add_option("-o,--output", intrinsics->output, "Output fishmocap-intrinsics/1 JSON")->required();
  intr->callback([intrinsics, &app] { RunIntrinsics(*intrinsics, app.get_option("--quiet")->as<bool>()); });
}

struct TankArgs {
  std::string tank_size, layout, output, report = "calibration.json";
  double glass = 0.004, water_level = 0.0, n_glass = 1.49, n_water = 1.333, marker_size = 0.02;
  std::vector<std::string> intrinsics, markers, points, view_through;
  bool detect_water_level = false;
  TankCalibrationOptions options;
};

void RunTank(const TankArgs& args) {
  const Tank tank = MakeTank(args.tank_size, args.glass, args.water_level, args.n_glass, args.n_water);
  const MarkerLayout layout =
      args.layout.empty() ? DefaultMarkerLayout(tank, args.marker_size) : ReadMarkerLayout(args.layout);
  std::map<std::string, TankCameraInput> by_name;
  std::vector<std::string> order;
  for (const std::string& entry : args.intrinsics) {
    const auto [name, path] = SplitCameraValue(entry, "--intrinsics", "CAM=INTRINSICS.json");
    by_name[name].name = name;
    by_name[name].intrinsics = ReadIntrinsics(path);
    order.push_back(name);
  }
  auto camera_of = [&](const std::string& name, const char* flag) -> TankCameraInput& {
    if (!by_name.count(name)) FISHMOCAP_THROW(flag << " " << name << "=…: camera '" << name << "' has no --intrinsics");
    return by_name[name];
  };
  for (const std::string& entry : args.markers) {
    const auto [name, path] = SplitCameraValue(entry, "--markers", "CAM=IMAGE");
    camera_of(name, "--markers").marker_image = path;
  }
  for (const std::string& entry : args.points) {
    const auto [name, path] = SplitCameraValue(entry, "--points", "CAM=POINTS.json");
    camera_of(name, "--points").points_file = path;
  }
  for (const std::string& entry : args.view_through) {
    const auto [name, face] = SplitCameraValue(entry, "--view-through", "CAM=FACE");
    const std::optional<ViewThrough> parsed = ParseViewThrough(face);
    if (!parsed) FISHMOCAP_THROW("--view-through " << entry << ": unknown face '" << face << "'");
    camera_of(name, "--view-through").view_through = parsed;
  }
  std::vector<TankCameraInput> cameras;
  for (const std::string& name : order) {
    const TankCameraInput& input = by_name[name];
    if (input.marker_image.empty() == input.points_file.empty()) {
      FISHMOCAP_THROW("camera '" << name << "': give exactly one of --markers " << name << "=IMAGE or --points " << name
                                 << "=POINTS.json");
    }
    cameras.push_back(input);
  }
  TankCalibrationOptions options = args.options;
  options.detect_water_level = args.detect_water_level;
  const TankCalibration calibration = CalibrateTank(tank, layout, cameras, options);
  WriteScene(calibration.scene, args.output);
  WriteText(args.report, TankCalibrationReportJson(calibration));
  for (size_t i = 0; i < calibration.scene.cameras.size(); ++i) {
    const SceneCamera& camera = calibration.scene.cameras[i];
    const Eigen::Vector3d center = camera.cam_from_world.Inverse().translation;
    const CameraPoseUncertainty& u = calibration.refinement.camera_uncertainty[i];
    LogInfo(
        "camera '{}' through {}: centre ({:.4f}, {:.4f}, {:.4f}) m ± ({:.2f}, {:.2f}, {:.2f}) mm, rotation ± {:.4f} "
        "deg, marker RMS {:.3f} px",
        camera.name, ViewThroughName(camera.view_through), center.x(), center.y(), center.z(),
        u.center_std_m.x() * 1000, u.center_std_m.y() * 1000, u.center_std_m.z() * 1000, Degrees(u.rotation_std_rad),
        calibration.refinement.marker_rms_px[i]);
  }
  LogInfo("wrote {} and {}", args.output, args.report);
}

void AddTankCommand(CLI::App* calibrate) {
  auto tank = std::make_shared<TankArgs>();
  CLI::App* tank_command = calibrate->add_subcommand("tank", "Camera poses relative to the tank from corner markers");
  tank_command->add_option("--tank", tank->tank_size, "Inner size W,D,H in metres")->required();
  tank_command->add_option("--glass", tank->glass, "Glass thickness, metres")->capture_default_str();
  tank_command->add_option("--water-level", tank->water_level, "Water level above the inner bottom, metres")
      ->required();
  tank_command->add_flag("--detect-water-level", tank->detect_water_level,
                         "Find the water level in the front camera's marker image (--water-level is the first guess)");
  tank_command->add_option("--n-glass", tank->n_glass, "Refractive index of the glass")->capture_default_str();
  tank_command->add_option("--n-water", tank->n_water, "Refractive index of the water")->capture_default_str();
  tank_command->add_option("--intrinsics", tank->intrinsics, "CAM=FILE from `calibrate intrinsics` (repeat)")
      ->required();
  tank_command->add_option("--markers", tank->markers, "CAM=IMAGE showing the corner markers");
  tank_command->add_option("--points", tank->points, "CAM=POINTS.json of clicked corner points");
  tank_command->add_option("--view-through", tank->view_through, "CAM=FACE (front, back, left, right, water_surface)");
  tank_command->add_option("--layout", tank->layout, "fishmocap-markers/1 layout (default: the tank's standard one)");
  tank_command->add_option("--marker-size", tank->marker_size, "Marker size of the default layout, metres")
      ->capture_default_str();
  tank_command->add_option("--min-markers", tank->options.min_markers, "Markers a camera must see")
      ->capture_default_str();
  tank_command->add_flag("--require-common-markers", tank->options.require_common_markers,
                         "Every camera must share a marker with another (an error names the cameras that do not)");
  tank_command->add_option("--report", tank->report, "Calibration report JSON")->capture_default_str();
  tank_command->add_option("-o,--output", tank->output, "Output scene JSON")->required();
  tank_command->callback([tank] { RunTank(*tank); });
}

struct FromPointsArgs {
  std::string points, tank_size, camera = "top", view_through, output, report;
  double glass = 0.004, water_level = 0.0, n_glass = 1.49, n_water = 1.333;
  bool principal_point = false, no_k1 = false;
};

void RunFromPoints(const FromPointsArgs& args) {
  const Tank tank = MakeTank(args.tank_size, args.glass, args.water_level, args.n_glass, args.n_water);
  CameraFromPointsOptions options;
  options.estimate_k1 = !args.no_k1;
  options.estimate_principal_point = args.principal_point;
  if (!args.view_through.empty()) {
    options.view_through = ParseViewThrough(args.view_through);
    if (!options.view_through) FISHMOCAP_THROW("--view-through: unknown face '" << args.view_through << "'");
  }
  const PickedCameraCalibration calibration =
      CalibrateFromPickedPoints(tank, ReadTankPointPicks(args.points), args.points, args.camera, options);
  for (const std::string& line : DescribePickedCalibration(calibration)) LogInfo("{}", line);
  WriteScene(calibration.scene, args.output);
  if (!args.report.empty()) WriteText(args.report, PickedCalibrationReportJson(calibration));
  LogInfo("wrote {}{}", args.output, args.report.empty() ? "" : " and " + args.report);
}

void AddFromPointsCommand(CLI::App* calibrate) {
  auto from_points = std::make_shared<FromPointsArgs>();
  CLI::App* from_points_command = calibrate->add_subcommand(
      "from-points", "One camera with unknown intrinsics from tank corners picked in its image (no board)");
  from_points_command->add_option("POINTS", from_points->points, "fishmocap-tank-points/1 file (from `scene pick`)")
      ->required();
  from_points_command->add_option("--tank", from_points->tank_size, "Inner size W,D,H in metres")->required();
  from_points_command->add_option("--glass", from_points->glass, "Glass thickness, metres")->capture_default_str();
  from_points_command
      ->add_option("--water-level", from_points->water_level, "Water level above the inner bottom, metres")
      ->required();
  from_points_command->add_option("--n-glass", from_points->n_glass, "Refractive index of the glass")
      ->capture_default_str();
  from_points_command->add_option("--n-water", from_points->n_water, "Refractive index of the water")
      ->capture_default_str();
  from_points_command->add_option("--camera", from_points->camera, "The camera's name in the scene")
      ->capture_default_str();
  from_points_command->add_option("--view-through", from_points->view_through,
                                  "Face it looks into the water through (default: chosen from its pose)");
  from_points_command->add_flag("--principal-point", from_points->principal_point,
                                "Estimate the principal point too (default: the image centre)");
  from_points_command->add_flag("--no-k1", from_points->no_k1, "Hold k1 at 0 (default: estimated where determined)");
  from_points_command->add_option("--report", from_points->report, "Report JSON: values, 1σ, residual per point");
  from_points_command->add_option("-o,--output", from_points->output, "Output scene JSON")->required();
  from_points_command->callback([from_points] { RunFromPoints(*from_points); });
}

struct RefineArgs {
  std::string scene, calibration, board, output, report = "refinement.json";
  std::vector<std::string> images;
  bool fix_glass = false, fix_water_level = false, refine_index = false;
};

void RunRefine(const RefineArgs& args) {
  const Scene scene = ReadScene(args.scene);
  RefineCalibrationOptions options;
  options.board = ParseBoardSpec(args.board);
  options.refinement.refine_glass_thickness = !args.fix_glass;
  options.refinement.refine_water_level = !args.fix_water_level;
  options.refinement.refine_water_index = args.refine_index;
  std::vector<std::pair<std::string, std::filesystem::path>> dirs;
  for (const std::string& entry : args.images) {
    const auto [name, dir] = SplitCameraValue(entry, "--images", "CAM=DIR");
    dirs.emplace_back(name, dir);
  }
  const RefineCalibration result =
      RefineCalibrationFromImages(scene, ReadMarkerObservations(args.calibration, scene), dirs, options);
  WriteScene(result.refined, args.output);
  WriteText(args.report, RefineReportJson(result));
  LogInfo("{} board views, {} corners", result.num_board_views, result.num_board_corners);
  for (const std::string& line : result.changes) LogInfo("  {}", line);
  LogInfo("wrote {} and {}", args.output, args.report);
}

void AddRefineCommand(CLI::App* calibrate) {
  auto refine = std::make_shared<RefineArgs>();
  CLI::App* refine_command = calibrate->add_subcommand("refine", "Refractive refinement from boards under water");
  refine_command->add_option("--scene", refine->scene, "Scene from `calibrate tank`")->required();
  refine_command->add_option("--calibration", refine->calibration, "Its calibration report (marker observations)")
      ->required();
  refine_command->add_option("--board", refine->board, "The under-water board (as for intrinsics)")->required();
  refine_command
      ->add_option("--images", refine->images, "CAM=DIR of under-water board images (same file name = same pose)")
      ->required();
  refine_command->add_flag("--fix-glass", refine->fix_glass, "Keep the glass thickness");
  refine_command->add_flag("--fix-water-level", refine->fix_water_level, "Keep the water level");
  refine_command->add_flag("--refine-index", refine->refine_index, "Also refine the water's refractive index");
  refine_command->add_option("--report", refine->report, "Refinement report JSON")->capture_default_str();
  refine_command->add_option("-o,--output", refine->output, "Output scene JSON")->required();
  refine_command->callback([refine] { RunRefine(*refine); });
}

struct MarkersArgs {
  std::string layout, tank_size, output;
  double glass = 0.004, marker_size = 0.02;
  int dpi = 300;
};

void RunMarkers(const MarkersArgs& args) {
  MarkerLayout layout;
  if (!args.tank_size.empty()) {
    Tank tank;
    tank.inner_size = ParseTankSize(args.tank_size);
    tank.glass_thickness = args.glass;
    layout = DefaultMarkerLayout(tank, args.marker_size);
  } else if (!args.layout.empty()) {
    layout = ReadMarkerLayout(args.layout);
  } else {
    FISHMOCAP_THROW("calibrate markers: give --layout FILE or --tank W,D,H");
  }
  const Image8 sheet = DrawMarkerSheet(layout, args.dpi);
  const std::string extension = std::filesystem::path(args.output).extension().string();
  if (extension == ".pdf") {
    WriteImagePdf(args.output, sheet, args.dpi);
  } else {
    WriteImage(args.output, sheet);
  }
  LogInfo("wrote {} markers ({} dictionary, {} mm) to {}", layout.markers.size(), layout.dictionary,
          layout.marker_size * 1000, args.output);
}

void AddMarkersCommand(CLI::App* calibrate) {
  auto markers = std::make_shared<MarkersArgs>();
  CLI::App* markers_command =
      calibrate->add_subcommand("markers", "Printable sheet of the corner markers (PNG or PDF)");
  markers_command->add_option("--layout", markers->layout, "fishmocap-markers/1 layout");
  markers_command->add_option("--tank", markers->tank_size, "Inner size W,D,H (metres) for the standard layout");
  markers_command->add_option("--glass", markers->glass, "Glass thickness, metres")->capture_default_str();
  markers_command->add_option("--marker-size", markers->marker_size, "Marker size, metres")->capture_default_str();
  markers_command->add_option("--dpi", markers->dpi, "Print resolution")->capture_default_str();
  markers_command->add_option("-o,--output", markers->output, "SHEET.png or SHEET.pdf")->required();
  markers_command->callback([markers] { RunMarkers(*markers); });
}

struct SynthArgs {
  std::string preset = "paper-dataset-1", output, air_board, water_board;
  bool with_side = false;
  SyntheticCalibrationOptions options;
};

void RunSynth(const SynthArgs& args, bool quiet) {
  SyntheticCalibrationOptions options = args.options;
  options.quiet = quiet;
  if (!args.air_board.empty()) options.air_board = ParseBoardSpec(args.air_board);
  if (!args.water_board.empty()) options.water_board = ParseBoardSpec(args.water_board);
  Scene truth = PresetScene(FindDatasetPreset(args.preset));
  if (args.with_side) {
    const Scene side = PresetScene(FindDatasetPreset("side-window"));
    truth.cameras.push_back(side.cameras.at(side.CameraIndex("side")));
  }
  WriteSyntheticCalibration(RenderSyntheticCalibration(truth, options), args.output);
  LogInfo("wrote calibration images of {} cameras to {} (boards: {}/boards.txt)", truth.cameras.size(), args.output,
          args.output);
}

void AddSynthCommand(CLI::App* calibrate, CLI::App& app) {
  auto synth = std::make_shared<SynthArgs>();
  CLI::App* synth_command = calibrate->add_subcommand("synth", "Ray-traced calibration images with ground truth");
  synth_command->add_option("--preset", synth->preset, "Dataset preset whose scene is used")->capture_default_str();
  synth_command->add_flag("--with-side-camera", synth->with_side, "Add the side-window preset's camera 'side'");
  synth_command->add_option("--views", synth->options.intrinsics_views, "Board views in air per camera")
      ->capture_default_str();
  synth_command->add_option("--underwater-views", synth->options.underwater_views, "Board poses under water")
      ->capture_default_str();
  synth_command->add_option("--air-board", synth->air_board,
                            "Board in air (default " + synth->options.air_board.ToString() + ")");
  synth_command->add_option("--water-board", synth->water_board,
                            "Board under water (default " + synth->options.water_board.ToString() + ")");
  synth_command->add_option("--noise", synth->options.noise_sigma, "Sensor noise sigma, grey levels")
      ->capture_default_str();
  synth_command->add_option("--blur", synth->options.blur_sigma, "Blur sigma, pixels")->capture_default_str();
  synth_command->add_option("--seed", synth->options.seed, "Random seed")->capture_default_str();
  synth_command->add_option("--threads", synth->options.num_threads, "Threads")->capture_default_str();
  synth_command->add_option("-o,--output", synth->output, "Output folder")->required();
  synth_command->callback([synth, &app] { RunSynth(*synth, app.get_option("--quiet")->as<bool>()); });
}

}  // namespace

void AddCalibrateCommands(CLI::App& app) {
  CLI::App* calibrate = app.add_subcommand(
      "calibrate", "Calibration: intrinsics, tank poses, a camera from picked points, refinement, markers");
  calibrate->require_subcommand(1);
  AddIntrinsicsCommand(calibrate, app);
  AddTankCommand(calibrate);
  AddFromPointsCommand(calibrate);
  AddRefineCommand(calibrate);
  AddMarkersCommand(calibrate);
  AddSynthCommand(calibrate, app);
}

}  // namespace fishmocap::cli
