// Tank calibration reports (`calibrate refine --calibration REPORT`): the
// marker observations that ReadMarkerObservations (io/calibration_files.h)
// reads, against the scene of the paper-dataset-1 preset.
#include "fishmocap/io/calibration_files.h"
#include "fishmocap/synth/dataset_presets.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fishmocap::fuzz::QuietLogging();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fishmocap::Scene scene = fishmocap::PresetScene(fishmocap::FindDatasetPreset("paper-dataset-1"));
  static const fishmocap::fuzz::TempFile file("report.json");
  const std::filesystem::path& path = file.Write(data, size);
  fishmocap::fuzz::ExpectParseOrError([&] { fishmocap::ReadMarkerObservations(path, scene); });
  return 0;
}
