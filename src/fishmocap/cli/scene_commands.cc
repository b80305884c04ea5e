// fishmocap scene check SCENE.json [--draw CAM=IMAGE -o CHECK.png]
// fishmocap scene pick INPUT [--frame N] [--points START.json] -o PICK.html
// fishmocap project --scene S --camera NAME --points IN.csv [--refraction M] -o OUT.csv
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "fishmocap/cli/commands.h"
#include "fishmocap/imaging/frame_source.h"
#include "fishmocap/imaging/image_io.h"
#include "fishmocap/io/pick_page.h"
#include "fishmocap/imaging/scene_check.h"
#include "fishmocap/pipeline/project_points.h"
#include "fishmocap/scene/scene.h"
#include "fishmocap/scene/tank_points.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap::cli {

void AddSceneCommands(CLI::App& app) {
  CLI::App* scene = app.add_subcommand("scene", "Scene files: check, pick the tank's corners");
  scene->require_subcommand(1);
  CLI::App* check = scene->add_subcommand("check", "Validate a scene file and print a summary");
  struct CheckArgs {
    std::string scene, draw, output;
  };
  auto check_args = std::make_shared<CheckArgs>();
  check->add_option("SCENE", check_args->scene, "fishmocap-scene/1 JSON file")->required();
  check->add_option("--draw", check_args->draw,
                    "CAM=IMAGE: draw the refracted tank edges, water line and back-wall grid on the camera's image");
  check->add_option("-o,--output", check_args->output, "Output PNG of --draw");
  check->callback([check_args] {
    const Scene scene_data = ReadScene(check_args->scene);
    std::cout << DescribeScene(scene_data);
    if (check_args->draw.empty()) return;
    const auto [camera_name, image_path] = SplitCameraValue(check_args->draw, "--draw", "CAM=IMAGE");
    if (check_args->output.empty()) FISHMOCAP_THROW("--draw needs -o CHECK.png");
    const int camera = scene_data.CameraIndex(camera_name);
    Image8 drawn;
    try {
      drawn = DrawSceneCheck(scene_data, camera, ReadImage(image_path, 3));
    } catch (const Error& error) {
      FISHMOCAP_THROW(image_path << ": " << error.what());
    }
    WriteImage(check_args->output, drawn);
    LogInfo("wrote {}", check_args->output);
  });

  struct PickArgs {
    std::string input, output, start;
    int frame = 0;
  };
  auto pick_args = std::make_shared<PickArgs>();
  CLI::App* pick = scene->add_subcommand("pick", "Write an offline page for clicking the tank's corners in an image");
  pick->add_option("INPUT", pick_args->input, "An image, a video or a folder of images of one camera")->required();
  pick->add_option("--frame", pick_args->frame, "Frame of a video or folder to show")->capture_default_str();
  pick->add_option("--points", pick_args->start, "fishmocap-tank-points/1 file to start from (edit earlier picks)");
  pick->add_option("-o,--output", pick_args->output, "Output HTML page")->required();
  pick->callback([pick_args] {
    const std::filesystem::path input = pick_args->input;
    Image8 image;
    if (std::filesystem::is_regular_file(input) && pick_args->frame == 0) {
      try {
        image = ReadImage(input, 3);
      } catch (const Error&) {
        // not an image: a video, below
      }
    }
    if (image.width == 0) {
      const std::unique_ptr<FrameSource> source = std::filesystem::is_directory(input)
                                                      ? FrameSource::OpenImages(input)
                                                      : FrameSource::OpenVideo(input);
      const FrameInput read = source->Read(pick_args->frame, &image);
      if (read != FrameInput::kOk) {
        FISHMOCAP_THROW(input.string() << ": --frame " << pick_args->frame << ": " << FrameInputName(read));
      }
    }
    const TankPointPicks start = pick_args->start.empty() ? TankPointPicks{} : ReadTankPointPicks(pick_args->start);
    WritePickPage(image, input.filename().string(), TankCorners(Tank{}), start, pick_args->output);
    LogInfo("wrote {}: open it in a browser, click the corners, save points.json, then run `fishmocap calibrate "
            "from-points points.json --tank W,D,H --water-level L -o scene.json`",
            pick_args->output);
  });

  struct ProjectArgs {
    std::string scene, camera, points, output, refraction = "exact";
  };
  auto args = std::make_shared<ProjectArgs>();
  CLI::App* project = app.add_subcommand("project", "Project 3-D points (CSV x,y,z) into a camera");
  project->add_option("--scene", args->scene, "Scene file")->required();
  project->add_option("--camera", args->camera, "Camera name")->required();
  project->add_option("--points", args->points, "Input CSV with header x,y,z (metres, world frame)")->required();
  project->add_option("--refraction", args->refraction, "exact, paper or none")
      ->check(CLI::IsMember({"exact", "paper", "none"}));
  project->add_option("-o,--output", args->output, "Output CSV u,v,status")->required();
  project->callback([args] {
    const Scene scene_data = ReadScene(args->scene);
    const RefractiveCamera camera = scene_data.MakeRefractiveCamera(scene_data.CameraIndex(args->camera));
    std::ifstream input(args->points);
    if (!input) FISHMOCAP_THROW(args->points << ": cannot open the points file");
    std::ostringstream buffer;  // written only when every row parsed
    const ProjectPointsSummary summary =
        ProjectPointsCsv(camera, ParseRefractionMethod(args->refraction), input, args->points, buffer);
    std::ofstream output(args->output);
    if (!output || !(output << buffer.str())) FISHMOCAP_THROW(args->output << ": cannot write");
    LogInfo("{} of {} points visible in camera '{}'; wrote {}", summary.num_visible, summary.num_points,
            args->camera, args->output);
  });
}

}  // namespace fishmocap::cli
