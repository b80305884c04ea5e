#include "fishmocap/pipeline/calibration_refinement.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/imaging/image_io.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap {

void RefineCalibrationOptions::Check() const {
  board.Check();
  refinement.Check();
  FISHMOCAP_CHECK(min_corners >= 4) << "min_corners: at least 4";
}

namespace {

// Board view name (the image's file name) -> the board corners seen in it,
// from every camera's folder (files in name order); board_view is not set
// yet. Images with fewer than min_corners corners are logged and skipped.
using BoardViews = std::map<std::string, std::vector<BoardCornerObservation>>;

BoardViews DetectBoardViews(const Scene& scene,
                            const std::vector<std::pair<std::string, std::filesystem::path>>& image_dirs,
                            const RefineCalibrationOptions& options) {
  const std::vector<Eigen::Vector3d> board_points = options.board.CornerPoints();
  BoardViews views;
  std::vector<std::string> rejected;
  for (const auto& [name, dir] : image_dirs) {
    const int camera = scene.CameraIndex(name);
    if (!std::filesystem::is_directory(dir)) FISHMOCAP_THROW(dir.string() << ": not a folder of board images");
    std::vector<std::filesystem::path> paths;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      if (entry.is_regular_file()) paths.push_back(entry.path());
    }
    std::sort(paths.begin(), paths.end());
    for (const std::filesystem::path& path : paths) {
      const BoardDetection detection = DetectBoard(ReadImage(path, 1), options.board);
      if (static_cast<int>(detection.pixels.size()) < options.min_corners) {
        rejected.push_back(path.string() + ": " + (detection.pixels.empty() ? "board not found" : "too few corners"));
        continue;
      }
      for (size_t i = 0; i < detection.pixels.size(); ++i) {
        views[path.filename().string()].push_back(
            {camera, 0, board_points[detection.corner_ids[i]], detection.pixels[i]});
      }
    }
  }
  for (const std::string& line : rejected) LogInfo("{}: not used", line);
  if (views.empty()) {
    FISHMOCAP_THROW(image_dirs.front().second.string() << ": no usable under-water board image ("
                                                       << options.board.ToString() << ")");
  }
  return views;
}

// Per board view (in the views' order): seen by one camera only. A board pose
// seen by two or more cameras ties them to each other through the water; one
// seen by one camera only constrains that camera's pose, the glass and the
// water level through the refraction alone (its own depth trades against the
// interface), together with the marker corners.
std::vector<bool> SingleCameraViews(const BoardViews& views) {
  std::vector<bool> single;
  for (const auto& [view_name, observations] : views) {
    std::set<int> cameras;
    for (const BoardCornerObservation& o : observations) cameras.insert(o.camera);
    single.push_back(cameras.size() == 1);
  }
  return single;
}

// Initial board poses, one per view in the views' order: PnP in the camera
// with most corners (ignoring refraction), then refined through the
// refraction with the scene fixed. Appends every view's corners, numbered by
// their board view, to `corners`.
std::vector<Rigid3d> InitialBoardPoses(const Scene& scene, BoardViews* views,
                                       std::vector<BoardCornerObservation>* corners) {
  std::vector<Rigid3d> world_from_board;
  for (auto& [view_name, observations] : *views) {
    std::map<int, int> per_camera;
    for (const BoardCornerObservation& o : observations) ++per_camera[o.camera];
    const int best = std::max_element(per_camera.begin(), per_camera.end(),
                                      [](const auto& a, const auto& b) { return a.second < b.second; })
                         ->first;
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Vector2d> pixels;
    for (const BoardCornerObservation& o : observations) {
      if (o.camera != best) continue;
      points.push_back(o.point_in_board);
      pixels.push_back(o.pixel);
    }
    const std::optional<Rigid3d> cam_from_board = SolvePnP(points, pixels, scene.cameras[best].pinhole);
    if (!cam_from_board) FISHMOCAP_THROW(view_name << ": camera '" << scene.cameras[best].name << "': no board pose");
    double rms = 0.0;
    const Rigid3d pose =
        RefineBoardPose(scene, scene.cameras[best].cam_from_world.Inverse() * *cam_from_board, observations, &rms);
    LogDebug("board view {}: initial refractive RMS {:.3f} px", view_name, rms);
    for (BoardCornerObservation& o : observations) {
      o.board_view = static_cast<int>(world_from_board.size());
      corners->push_back(o);
    }
    world_from_board.push_back(pose);
  }
  return world_from_board;
}

// What each kind of board view contributed to `result` (refined already):
// per kind (single[v]: board view v is seen by one camera), its views,
// corners and their reprojection RMS in the refined scene.
void CountBoardViewKinds(const std::vector<bool>& single, const std::vector<BoardCornerObservation>& corners,
                         RefineCalibration* result) {
  std::vector<RefractiveCamera> refined_cameras;
  for (int c = 0; c < static_cast<int>(result->refined.cameras.size()); ++c) {
    refined_cameras.push_back(result->refined.MakeRefractiveCamera(c));
  }
  std::array<double, 2> squared_sum = {0.0, 0.0};
  for (const BoardCornerObservation& o : corners) {
    const int kind = single[size_t(o.board_view)] ? 1 : 0;
    ++result->board_corners_of_kind[kind];
    Eigen::Vector2d pixel;
    const Eigen::Vector3d point = result->refinement.world_from_board[size_t(o.board_view)] * o.point_in_board;
    if (refined_cameras[size_t(o.camera)].Project(point, RefractionMethod::kExact, &pixel) == Visibility::kOk) {
      squared_sum[size_t(kind)] += (pixel - o.pixel).squaredNorm();
    }
  }
  for (int kind = 0; kind < 2; ++kind) {
    result->board_views_of_kind[kind] = static_cast<int>(std::count(single.begin(), single.end(), kind == 1));
    result->board_rms_px_of_kind[kind] = result->board_corners_of_kind[kind] > 0
                                             ? std::sqrt(squared_sum[kind] / result->board_corners_of_kind[kind])
                                             : 0.0;
  }
}

// Rotation angle (radians) between two rotations.
double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) { return a.angularDistance(b); }

// The human lines of result->changes (refined and counted already): the board
// views of each kind, the solver's notes, how far each camera moved and the
// tank values before and after.
void DescribeChanges(const Scene& scene, RefineCalibration* result) {
  auto add = [&](const std::string& line) { result->changes.push_back(line); };
  {
    std::ostringstream views_line;
    views_line << "board views: " << result->board_views_of_kind[0] << " seen by two or more cameras ("
               << result->board_corners_of_kind[0] << " corners, RMS " << result->board_rms_px_of_kind[0] << " px), "
               << result->board_views_of_kind[1] << " by one camera (" << result->board_corners_of_kind[1]
               << " corners, RMS " << result->board_rms_px_of_kind[1] << " px)";
    add(views_line.str());
  }
  if (!result->refinement.converged) add("the solver stopped before converging: " + result->refinement.report);
  for (const std::string& note : result->refinement.notes) add(note);
  std::ostringstream line;
  for (size_t i = 0; i < scene.cameras.size(); ++i) {
    const Rigid3d& before = scene.cameras[i].cam_from_world;
    const Rigid3d& after = result->refined.cameras[i].cam_from_world;
    line.str("");
    line << "camera '" << scene.cameras[i].name << "': centre moved "
         << (after.Inverse().translation - before.Inverse().translation).norm() * 1000 << " mm, rotated "
         << Degrees(AngleBetween(before.rotation, after.rotation)) << " deg; board RMS "
         << result->refinement.board_rms_px[i] << " px, marker RMS " << result->refinement.marker_rms_px[i] << " px";
    add(line.str());
  }
  const Tank& a = scene.tank;
  const Tank& b = result->refined.tank;
  const SceneRefinementResult& r = result->refinement;
  auto tank_line = [&](const char* name, double before, double after, double std_dev, double to_mm, const char* unit) {
    line.str("");
    const std::string suffix = *unit ? std::string(" ") + unit : "";
    line << name << " " << before;
    if (after == before && std_dev == 0) {
      line << suffix << " (kept)";
    } else {
      line << " -> " << after << suffix << " (" << (after - before) * to_mm << (to_mm == 1 ? "" : " mm") << ", std "
           << std_dev * to_mm << (to_mm == 1 ? "" : " mm") << ")";
    }
    add(line.str());
  };
  tank_line("water level", a.water_level, b.water_level, r.water_level_std_m, 1000, "m");
  tank_line("glass thickness", a.glass_thickness, b.glass_thickness, r.glass_thickness_std_m, 1000, "m");
  tank_line("water index", a.n_water, b.n_water, r.water_index_std, 1, "");
}

}  // namespace

RefineCalibration RefineCalibrationFromImages(const Scene& scene, const std::vector<MarkerCornerObservation>& markers,
                                              const std::vector<std::pair<std::string, std::filesystem::path>>& image_dirs,
                                              const RefineCalibrationOptions& options) {
  options.Check();
  FISHMOCAP_CHECK(!image_dirs.empty()) << "no under-water board images given";
  BoardViews views = DetectBoardViews(scene, image_dirs, options);
  const std::vector<bool> single = SingleCameraViews(views);
  std::vector<BoardCornerObservation> corners;
  const std::vector<Rigid3d> world_from_board = InitialBoardPoses(scene, &views, &corners);
  RefineCalibration result;
  result.initial = scene;
  result.num_board_views = static_cast<int>(world_from_board.size());
  result.num_board_corners = static_cast<int>(corners.size());
  result.refinement = RefineScene(scene, world_from_board, markers, corners, options.refinement);
  result.refined = result.refinement.scene;
  CountBoardViewKinds(single, corners, &result);
  DescribeChanges(scene, &result);
  return result;
}

}  // namespace fishmocap
