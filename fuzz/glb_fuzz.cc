// .glb model files (model/gltf_io.h): ReadGltf takes a path only, so each
// input is written to one temporary .glb file.
#include "fishmocap/model/gltf_io.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fishmocap::fuzz::QuietLogging();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fishmocap::fuzz::TempFile file("model.glb");
  const std::filesystem::path& path = file.Write(data, size);
  fishmocap::fuzz::ExpectParseOrError([&] { fishmocap::ReadGltf(path); });
  return 0;
}
