// Shared by the libFuzzer targets: the one temporary file of a process that a
// path-only parser reads, and the rule that a parser either returns or throws
// fishmocap::Error. Any other exception is reported and aborts, so libFuzzer
// records the input as a crash.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>

#include "fishmocap/util/check.h"
#include "fishmocap/util/logging.h"

namespace fishmocap::fuzz {

// A file in the temporary directory, one per process and file name ending
// (the glTF reader chooses the format by the extension), removed at exit.
class TempFile {
 public:
  explicit TempFile(const std::string& name)
      : path_(std::filesystem::temp_directory_path() / ("fishmocap-fuzz-" + std::to_string(::getpid()) + "-" + name)) {}
  ~TempFile() {
    std::error_code ignored;
    std::filesystem::remove(path_, ignored);
  }
  // Replaces the file's contents with `size` bytes at `data`.
  const std::filesystem::path& Write(const uint8_t* data, size_t size) const {
    std::ofstream stream(path_, std::ios::binary | std::ios::trunc);
    stream.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    if (!stream) {
      std::fprintf(stderr, "cannot write %s\n", path_.c_str());
      std::abort();
    }
    return path_;
  }

 private:
  std::filesystem::path path_;
};

// Runs `parse`: returning or throwing fishmocap::Error are both fine.
template <typename Parse>
void ExpectParseOrError(Parse&& parse) {
  try {
    parse();
  } catch (const Error&) {
    // The expected way to refuse an input.
  } catch (const std::exception& other) {
    std::fprintf(stderr, "not a fishmocap::Error: %s\n", other.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "an exception that is not a std::exception\n");
    std::abort();
  }
}

inline std::string AsString(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// The readers warn about what they repair; the fuzzer runs them millions of times.
inline void QuietLogging() { SetLogLevel(LogLevel::kOff); }

}  // namespace fishmocap::fuzz
