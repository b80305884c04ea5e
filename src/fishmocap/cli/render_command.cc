// fishmocap render --scene S --model M --camera NAME --pose "x=…,y=…,…" [--fill] [--background IMG] -o FILE.png
#include <memory>

#include "fishmocap/cli/commands.h"
#include "fishmocap/pipeline/render_contour.h"
#include "fishmocap/util/logging.h"

namespace fishmocap::cli {

void AddRenderCommand(CLI::App& app) {
  struct Args {
    RenderContourOptions options;
    std::string output;
  };
  auto args = std::make_shared<Args>();
  CLI::App* render = app.add_subcommand("render", "Draw the model's outer contour in one camera");
  render->add_option("--scene", args->options.scene, "Scene file")->required();
  render->add_option("--model", args->options.model, "glTF model file or built-in species")->required();
  render->add_option("--model-forward", args->options.model_forward, "File axis pointing to the snout")
      ->capture_default_str();
  render->add_option("--model-up", args->options.model_up, "File axis pointing up")->capture_default_str();
  render->add_option("--camera", args->options.camera, "Camera name")->required();
  render->add_option("--pose", args->options.pose,
                     "x,y,z (m), yaw,pitch,roll,bend or bend_K (deg), scale: e.g. \"x=0.13,y=0.09,z=0.07,yaw=30\"")
      ->required();
  render->add_option("--refraction", args->options.refraction, "exact, paper or none")
      ->check(CLI::IsMember({"exact", "paper", "none"}));
  render->add_option("--background", args->options.background, "Image to draw on (default: black)");
  render->add_flag("--fill", args->options.fill, "Also draw the ray-traced mask");
  render->add_option("-o,--output", args->output, "Output PNG")->required();
  render->callback([args] {
    const int samples = RenderContour(args->options, args->output);
    LogInfo("drew {} contour samples to {}", samples, args->output);
  });
}

}  // namespace fishmocap::cli
