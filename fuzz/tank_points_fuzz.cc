// Picked tank points (fishmocap-tank-points/1, the file `scene pick` saves and
// `calibrate from-points` / `calibrate tank --points` read): ParseTankPointPicks
// in scene/tank_points.h, the in-memory entry point of ReadTankPointPicks.
#include "fishmocap/scene/tank_points.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fishmocap::fuzz::QuietLogging();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fishmocap::fuzz::ExpectParseOrError(
      [&] { fishmocap::ParseTankPointPicks(fishmocap::fuzz::AsString(data, size), "points.json"); });
  return 0;
}
