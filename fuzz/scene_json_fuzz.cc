// Scene files (fishmocap-scene/1, scene/scene.h): ParseScene, the in-memory
// entry point of ReadScene; every camera's refractive model is built too.
#include "fishmocap/scene/scene.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fishmocap::fuzz::QuietLogging();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fishmocap::fuzz::ExpectParseOrError([&] {
    const fishmocap::Scene scene = fishmocap::ParseScene(fishmocap::fuzz::AsString(data, size), "scene.json");
    for (size_t i = 0; i < scene.cameras.size(); ++i) scene.MakeRefractiveCamera(static_cast<int>(i));
  });
  return 0;
}
