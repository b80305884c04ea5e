// The points CSV of `fishmocap project` (pipeline/project_points.h), read
// from memory and projected into the first camera of the paper-dataset-1
// preset with the exact and the paper's refraction.
#include <sstream>

#include "fishmocap/pipeline/project_points.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fishmocap::fuzz::QuietLogging();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fishmocap::RefractiveCamera camera =
      fishmocap::PresetScene(fishmocap::FindDatasetPreset("paper-dataset-1")).MakeRefractiveCamera(0);
  const std::string text = fishmocap::fuzz::AsString(data, size);
  for (const fishmocap::RefractionMethod method :
       {fishmocap::RefractionMethod::kExact, fishmocap::RefractionMethod::kPaper}) {
    fishmocap::fuzz::ExpectParseOrError([&] {
      std::istringstream input(text);
      std::ostringstream output;
      fishmocap::ProjectPointsCsv(camera, method, input, "points.csv", output);
    });
  }
  return 0;
}
