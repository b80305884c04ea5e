// The `model` sub-commands of the fishmocap binary.
//
// Declaration for commands.h (registered by main.cc):
//   void AddModelCommands(CLI::App& app);  // model info, model export
//
//   fishmocap model info MODEL [--model-forward AXIS --model-up AXIS]
//   fishmocap model export (--species NAME | --model MODEL) [--scale F] [--height H] [--width W] [--fins F]
//                          -o MODEL.glb|MODEL.gltf
//
// MODEL is a glTF file (.gltf or .glb) or a built-in species name. Needs
// fishmocap_model linked into the binary.
#include <CLI/CLI.hpp>
#include <iostream>
#include <memory>
#include <string>

#include "fishmocap/model/fish_shape.h"
#include "fishmocap/model/gltf_io.h"
#include "fishmocap/model/model_info.h"
#include "fishmocap/model/species.h"
#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap::cli {

void AddModelCommands(CLI::App& app) {
  CLI::App* model = app.add_subcommand("model", "Inspect and export fish models");
  model->require_subcommand(1);

  struct InfoArgs {
    std::string model;
    GltfReadOptions read;
  };
  auto info_args = std::make_shared<InfoArgs>();
  CLI::App* info = model->add_subcommand("info", "Print a model's skeleton, mesh groups and size");
  info->add_option("MODEL", info_args->model, "glTF file (.gltf/.glb) or built-in species name")->required();
  info->add_option("--model-forward", info_args->read.axes.forward,
                   "File axis pointing to the snout (+x, -x, +y, -y, +z, -z)")
      ->capture_default_str();
  info->add_option("--model-up", info_args->read.axes.up, "File axis pointing up")->capture_default_str();
  info->callback([info_args] { std::cout << ModelInfo(LoadModel(info_args->model, info_args->read)); });

  struct ExportArgs {
    std::string species, model, output;
    double scale = 1.0;
    double height = 1.0, width = 1.0, fins = 1.0;  // FishShape factors, uniform
    GltfReadOptions read;                          // axes of --model
  };
  auto export_args = std::make_shared<ExportArgs>();
  std::string species_list;
  for (const SpeciesInfo& species : BuiltInSpecies()) {
    species_list += (species_list.empty() ? "" : ", ") + species.name;
  }
  CLI::App* export_command =
      model->add_subcommand("export", "Write a built-in species or a model as glTF 2.0 with its skin");
  CLI::Option* species_option =
      export_command->add_option("--species", export_args->species, "Species: " + species_list);
  export_command->add_option("--model", export_args->model, "Or a glTF file (.gltf/.glb) to rewrite")
      ->excludes(species_option);
  export_command
      ->add_option("--model-forward", export_args->read.axes.forward, "File axis of --model pointing to the snout")
      ->capture_default_str();
  export_command->add_option("--model-up", export_args->read.axes.up, "File axis of --model pointing up")
      ->capture_default_str();
  export_command->add_option("--scale", export_args->scale, "Uniform scale factor about the root joint (> 0)")
      ->capture_default_str();
  export_command
      ->add_option("--height", export_args->height,
                   "Factor of the body's height along its whole length (an individual; > 0)")
      ->capture_default_str();
  export_command->add_option("--width", export_args->width, "Factor of the body's width (> 0)")->capture_default_str();
  export_command->add_option("--fins", export_args->fins, "Factor of every fin's extent (> 0)")->capture_default_str();
  export_command->add_option("-o,--output", export_args->output, "Output file (.glb or .gltf)")->required();
  export_command->callback([export_args] {
    if (export_args->species.empty() == export_args->model.empty()) {
      FISHMOCAP_THROW("model export: give either --species or --model");
    }
    FishModel fish = export_args->model.empty() ? MakeSpeciesModel(export_args->species)
                                                : LoadModel(export_args->model, export_args->read);
    if (export_args->height != 1.0 || export_args->width != 1.0 || export_args->fins != 1.0) {
      FishShape shape = FishShape::Identity(fish);
      shape.height.assign(kShapeStations, export_args->height);
      shape.width.assign(kShapeStations, export_args->width);
      shape.fins.assign(shape.fins.size(), export_args->fins);
      fish = ApplyShape(fish, shape);
    }
    if (export_args->scale != 1.0) ScaleModel(export_args->scale, &fish);
    WriteGltf(fish, export_args->output);
    LogInfo("wrote {} ({} vertices, {} triangles) to {}", fish.name, fish.vertices.size(), fish.NumTriangles(),
            export_args->output);
  });
}

}  // namespace fishmocap::cli
