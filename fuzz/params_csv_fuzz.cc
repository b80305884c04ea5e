// params.csv as the exporters read it (io/results_csv.h): ReadParamsCsv takes a
// path only, so each input is written to one temporary file.
#include "fishmocap/io/results_csv.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fishmocap::fuzz::QuietLogging();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fishmocap::fuzz::TempFile file("params.csv");
  const std::filesystem::path& path = file.Write(data, size);
  fishmocap::fuzz::ExpectParseOrError([&] { fishmocap::ReadParamsCsv(path); });
  return 0;
}
