// Marker layout files (fishmocap-markers/1, `calibrate tank --layout`,
// `calibrate markers --layout`): ReadMarkerLayout in io/calibration_files.h.
#include "fishmocap/io/calibration_files.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fishmocap::fuzz::QuietLogging();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fishmocap::fuzz::TempFile file("markers.json");
  const std::filesystem::path& path = file.Write(data, size);
  fishmocap::fuzz::ExpectParseOrError([&] { fishmocap::ReadMarkerLayout(path); });
  return 0;
}
