// The points CSV of `fishmocap project` (pipeline/project_points.h), read from
// memory and projected into the demo scene's first camera with the exact and
// the paper's refraction.
#include <sstream>

#include "fishmocap/pipeline/demo.h"
#include "fishmocap/pipeline/project_points.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fishmocap::fuzz::QuietLogging();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fishmocap::RefractiveCamera camera = fishmocap::DefaultScene().MakeRefractiveCamera(0);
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
