#include "fishmocap/testing/test_utils.h"

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace fishmocap::testing {

std::mt19937_64& Random() {
  static std::mt19937_64 generator(1);
  return generator;
}

void SeedRandom(unsigned long seed) { Random().seed(seed); }

double Uniform(double low, double high) {
  return std::uniform_real_distribution<double>(low, high)(Random());
}

TempDir::TempDir() {
  std::string pattern = (std::filesystem::temp_directory_path() / "fishmocap_test_XXXXXX").string();
  if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  path_ = pattern;
}

TempDir::~TempDir() {
  std::error_code ignored;
  std::filesystem::remove_all(path_, ignored);
}

std::filesystem::path SourceDir() {
  const char* dir = std::getenv("FISHMOCAP_SOURCE_DIR");
  return dir ? std::filesystem::path(dir) : std::filesystem::current_path();
}

void WriteFile(const std::filesystem::path& path, const std::string& text) {
  std::ofstream stream(path);
  if (!stream) throw std::runtime_error("cannot write " + path.string());
  stream << text;
}

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream stream(path);
  std::ostringstream text;
  text << stream.rdbuf();
  return text.str();
}

}  // namespace fishmocap::testing
