// The `model` sub-commands of the fishmocap binary.
//
// Declaration for commands.h (registered by main.cc):
//   void AddModelCommands(CLI::App& app);  // model info, model export
//
//   fishmocap model info MODEL [--model-forward AXIS --model-up AXIS]
//   fishmocap model export (--species NAME | --model MODEL) [--scale F] -o MODEL.glb|MODEL.gltf
//
// MODEL is a glTF file (.gltf or .glb) or a built-in species name. Needs
// fishmocap_model linked into the binary.
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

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
  info->add_option("MODEL", info_args->model, "glTF file (.gltf/.glb) or built-in species name")
      ->required();
  info->add_option("--model-forward", info_args->read.axes.forward,
                   "File axis pointing to the snout (+x, -x, +y, -y, +z, -z)")
      ->capture_default_str();
  info->add_option("--model-up", info_args->read.axes.up, "File axis pointing up")
      ->capture_default_str();
  info->callback([info_args] {
    std::cout << ModelInfo(LoadModel(info_args->model, info_args->read));
  });

  struct ExportArgs {
    std::string species, model, output;
    double scale = 1.0;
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
  export_command->add_option("--scale", export_args->scale, "Uniform scale factor about the root joint (> 0)")
      ->capture_default_str();
  export_command->add_option("-o,--output", export_args->output, "Output file (.glb or .gltf)")
      ->required();
  export_command->callback([export_args] {
    if (export_args->species.empty() == export_args->model.empty()) {
      FISHMOCAP_THROW("model export: give either --species or --model");
    }
    FishModel fish = export_args->model.empty() ? MakeSpeciesModel(export_args->species)
                                                : LoadModel(export_args->model);
    if (export_args->scale != 1.0) ScaleModel(export_args->scale, &fish);
    WriteGltf(fish, export_args->output);
    LogInfo("wrote {} ({} vertices, {} triangles) to {}", fish.name, fish.vertices.size(),
            fish.NumTriangles(), export_args->output);
  });
}

}  // namespace fishmocap::cli
