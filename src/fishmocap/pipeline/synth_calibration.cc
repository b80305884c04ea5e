#include "fishmocap/pipeline/synth_calibration.h"

#include <cmath>
#include <cstdio>
#include <fstream>

#include "fishmocap/io/calibration_files.h"
#include "fishmocap/synth/calibration_renderer.h"
#include "fishmocap/synth/seeded_random.h"
#include "fishmocap/synth/tank_tracer.h"
#include "fishmocap/util/angles.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/progress.h"

namespace fishmocap {
namespace {

constexpr int kBoardPixelsPerSquare = 64;
constexpr int kMarkerTexturePixels = 120;
// Distance kept between an under-water board (with its paper margin) and the
// glass or the surface, metres.
constexpr double kWaterClearance = 0.004;

Eigen::Vector2d BoardSize(const BoardSpec& spec) {
  return Eigen::Vector2d(spec.squares_x, spec.squares_y) * spec.square_size;
}

Eigen::Quaterniond RandomTilt(SeededSequence* random, double max_angle) {
  const Eigen::Vector3d axis(random->Uniform(-1, 1), random->Uniform(-1, 1), random->Uniform(-1, 1));
  return Eigen::Quaterniond(Eigen::AngleAxisd(random->Uniform(-max_angle, max_angle), axis.normalized()));
}

// A board in front of the camera: its centre on the ray through a point of a
// 3×3 grid over the image (then random), 0.45-0.7 m away, tilted by 20-45°
// about an in-plane axis (strong perspective fixes the focal length) and
// turned by up to 20° in its plane.
Rigid3d AirBoardPose(const PinholeCamera& pinhole, const BoardSpec& board, int view, SeededSequence* random) {
  const int cell = view % 9;
  const double nx = ((cell % 3) - 1) * 0.45 + random->Uniform(-0.05, 0.05);
  const double ny = ((cell / 3) - 1) * 0.45 + random->Uniform(-0.05, 0.05);
  const double depth = random->Uniform(0.45, 0.7);
  const Eigen::Vector3d centre(nx * pinhole.width() / (2 * pinhole.fx()) * depth,
                               ny * pinhole.height() / (2 * pinhole.fy()) * depth, depth);
  const double azimuth = random->Uniform(0, 2 * kPi);
  const double tilt = Radians(random->Uniform(20.0, 45.0));
  const Eigen::Quaterniond rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(azimuth), std::sin(azimuth), 0.0))) *
      Eigen::Quaterniond(Eigen::AngleAxisd(Radians(random->Uniform(-20.0, 20.0)), Eigen::Vector3d::UnitZ()));
  const Eigen::Vector3d board_centre(0.5 * BoardSize(board).x(), 0.5 * BoardSize(board).y(), 0.0);
  return Rigid3d(rotation, centre - rotation * board_centre);
}

// Directions the printed side of the under-water board faces, in turn: the
// front and the top camera, the front and a right-window camera, the top and
// a right-window camera.
const Eigen::Vector3d kBoardFacings[] = {{0.0, -1.0, 1.0}, {1.0, -0.7, 0.2}, {0.6, -0.3, 1.0}};

// A board under water, its printed side facing kBoardFacings[view % 3], wholly
// inside the water with clearance.
Rigid3d WaterBoardPose(const Tank& tank, const BoardSpec& board, int view, SeededSequence* random) {
  const Eigen::Vector3d facing = kBoardFacings[view % 3].normalized();
  Eigen::Matrix3d axes;  // columns: board x, y, z in the world
  axes.col(2) = -facing;
  axes.col(0) = (Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitX().dot(axes.col(2)) * axes.col(2)).normalized();
  axes.col(1) = axes.col(2).cross(axes.col(0));
  const Eigen::Vector2d size = BoardSize(board);
  const double margin = 0.5 * board.square_size;
  const Eigen::Vector3d high(tank.inner_size.x(), tank.inner_size.y(), tank.water_level);
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const Eigen::Quaterniond rotation = RandomTilt(random, Radians(15.0)) * Eigen::Quaterniond(axes);
    const Eigen::Vector3d centre(random->Uniform(0.25, 0.75) * high.x(), random->Uniform(0.25, 0.75) * high.y(),
                                 random->Uniform(0.25, 0.7) * high.z());
    const Rigid3d world_from_board(rotation, centre - rotation * Eigen::Vector3d(0.5 * size.x(), 0.5 * size.y(), 0));
    bool inside = true;
    for (int corner = 0; corner < 4; ++corner) {
      const Eigen::Vector3d on_board((corner & 1) ? size.x() + margin : -margin, (corner & 2) ? size.y() + margin : -margin, 0);
      const Eigen::Vector3d p = world_from_board * on_board;
      inside = inside && (p.array() > kWaterClearance).all() && (p.array() < high.array() - kWaterClearance).all();
    }
    if (inside) return world_from_board;
  }
  FISHMOCAP_THROW("the under-water board " << board.ToString() << " does not fit in the water");
}

TexturedRectangle BoardRectangle(const BoardSpec& spec, const Image8& texture, const Rigid3d& world_from_board) {
  return {world_from_board, BoardSize(spec), 0.5 * spec.square_size, &texture};
}

// The marker as a printed square: plane x along the top edge, y down the print.
TexturedRectangle MarkerRectangle(const TankMarker& marker, double size, const Image8& texture) {
  Eigen::Matrix3d axes;
  axes.col(0) = (marker.corners[1] - marker.corners[0]).normalized();
  axes.col(1) = (marker.corners[3] - marker.corners[0]).normalized();
  axes.col(2) = axes.col(0).cross(axes.col(1));
  return {Rigid3d(Eigen::Quaterniond(axes), marker.corners[0]), Eigen::Vector2d(size, size), 0.25 * size, &texture};
}

CalibrationRenderOptions RenderOptions(const SyntheticCalibrationOptions& options, uint64_t image_key) {
  CalibrationRenderOptions render;
  render.blur_sigma = options.blur_sigma;
  render.noise_sigma = options.noise_sigma;
  render.noise_seed = HashKeys(options.seed, image_key);
  render.num_threads = options.num_threads;
  return render;
}

std::string Numbered(const char* stem, int index) {
  char name[32];
  std::snprintf(name, sizeof(name), "%s_%02d.png", stem, index);
  return name;
}

}  // namespace

void SyntheticCalibrationOptions::Check() const {
  FISHMOCAP_CHECK(intrinsics_views >= 3) << "intrinsics_views: at least 3";
  FISHMOCAP_CHECK(underwater_views >= 0) << "underwater_views: must be >= 0";
  air_board.Check();
  water_board.Check();
  FISHMOCAP_CHECK(marker_size > 0) << "marker_size: must be positive";
  FISHMOCAP_CHECK(num_threads >= 1) << "num_threads: at least 1";
}

SyntheticCalibration RenderSyntheticCalibration(const Scene& truth, const SyntheticCalibrationOptions& options) {
  options.Check();
  SyntheticCalibration data;
  data.truth = truth;
  data.options = options;
  data.layout = DefaultMarkerLayout(truth.tank, options.marker_size);
  const TankMedia media(truth.tank);
  const Image8 air_texture = DrawBoard(options.air_board, kBoardPixelsPerSquare);
  const Image8 water_texture = DrawBoard(options.water_board, kBoardPixelsPerSquare);
  std::vector<Image8> marker_textures;
  for (const TankMarker& marker : data.layout.markers) {
    marker_textures.push_back(DrawMarker(data.layout.dictionary, marker.id, kMarkerTexturePixels));
  }
  std::vector<TexturedRectangle> markers;
  for (size_t i = 0; i < data.layout.markers.size(); ++i) {
    markers.push_back(MarkerRectangle(data.layout.markers[i], data.layout.marker_size, marker_textures[i]));
  }
  SeededSequence water_random(options.seed, /*stream=*/1000);
  for (int view = 0; view < options.underwater_views; ++view) {
    data.world_from_water_board.push_back(WaterBoardPose(truth.tank, options.water_board, view, &water_random));
  }
  const int num_cameras = static_cast<int>(truth.cameras.size());
  Progress progress("calibration images",
                    static_cast<int64_t>(num_cameras) * (options.intrinsics_views + 1 + options.underwater_views),
                    options.quiet);
  uint64_t image_key = 0;
  for (int c = 0; c < num_cameras; ++c) {
    const SceneCamera& camera = truth.cameras[c];
    SeededSequence random(options.seed, /*stream=*/c);
    data.intrinsics_images.emplace_back();
    data.cam_from_air_board.emplace_back();
    for (int view = 0; view < options.intrinsics_views; ++view) {
      const Rigid3d cam_from_board = AirBoardPose(camera.pinhole, options.air_board, view, &random);
      const Rigid3d world_from_board = camera.cam_from_world.Inverse() * cam_from_board;
      data.intrinsics_images.back().push_back(RenderCalibrationImage(
          std::nullopt, camera, {BoardRectangle(options.air_board, air_texture, world_from_board)}, {},
          RenderOptions(options, image_key++)));
      data.cam_from_air_board.back().push_back(cam_from_board);
      progress.Advance();
    }
    data.marker_images.push_back(RenderCalibrationImage(media, camera, markers, {}, RenderOptions(options, image_key++)));
    progress.Advance();
    data.underwater_images.emplace_back();
    for (const Rigid3d& world_from_board : data.world_from_water_board) {
      data.underwater_images.back().push_back(RenderCalibrationImage(
          media, camera, {}, {BoardRectangle(options.water_board, water_texture, world_from_board)},
          RenderOptions(options, image_key++)));
      progress.Advance();
    }
  }
  return data;
}

void WriteSyntheticCalibration(const SyntheticCalibration& data, const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  fs::create_directories(dir / "markers");
  WriteScene(data.truth, dir / "scene_true.json");
  {
    std::ofstream layout(dir / "markers.json");
    if (!(layout << MarkerLayoutToJson(data.layout))) FISHMOCAP_THROW((dir / "markers.json").string() << ": cannot write");
    std::ofstream boards(dir / "boards.txt");
    if (!(boards << "air " << data.options.air_board.ToString() << "\nwater " << data.options.water_board.ToString()
                 << "\n")) {
      FISHMOCAP_THROW((dir / "boards.txt").string() << ": cannot write");
    }
  }
  for (size_t c = 0; c < data.truth.cameras.size(); ++c) {
    const std::string& name = data.truth.cameras[c].name;
    fs::create_directories(dir / "intrinsics" / name);
    for (size_t view = 0; view < data.intrinsics_images[c].size(); ++view) {
      WriteImage(dir / "intrinsics" / name / Numbered("view", static_cast<int>(view)), data.intrinsics_images[c][view]);
    }
    WriteImage(dir / "markers" / (name + ".png"), data.marker_images[c]);
    if (data.underwater_images[c].empty()) continue;
    fs::create_directories(dir / "underwater" / name);
    for (size_t view = 0; view < data.underwater_images[c].size(); ++view) {
      WriteImage(dir / "underwater" / name / Numbered("board", static_cast<int>(view)), data.underwater_images[c][view]);
    }
  }
}

}  // namespace fishmocap
