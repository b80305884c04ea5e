// Helpers shared by the tests: the seeded random generator, a temporary
// directory, and the path of the source tree.
#pragma once

#include <filesystem>
#include <random>
#include <string>

#include <Eigen/Core>

namespace fishmocap::testing {

// The generator every test draws from; seeded by the test main.
std::mt19937_64& Random();
void SeedRandom(unsigned long seed);
// Uniform in [low, high).
double Uniform(double low, double high);

// A fresh directory under the system temp dir, removed with the object.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// The source tree (FISHMOCAP_SOURCE_DIR, set by CTest).
std::filesystem::path SourceDir();

// Writes text to a file.
void WriteFile(const std::filesystem::path& path, const std::string& text);

// The whole text of a file ("" when it cannot be read).
std::string ReadText(const std::filesystem::path& path);

}  // namespace fishmocap::testing
