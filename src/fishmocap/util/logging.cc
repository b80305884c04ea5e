#include "fishmocap/util/logging.h"

#include <spdlog/sinks/stdout_color_sinks.h>

namespace fishmocap {

spdlog::logger& Logger() {
  static std::shared_ptr<spdlog::logger> logger = [] {
    auto created = spdlog::stderr_color_mt("fishmocap");
    created->set_pattern("%^%l%$: %v");
    created->set_level(spdlog::level::info);
    return created;
  }();
  return *logger;
}

void SetLogLevel(LogLevel level) {
  static constexpr spdlog::level::level_enum kLevels[] = {
      spdlog::level::debug, spdlog::level::info, spdlog::level::warn, spdlog::level::err,
      spdlog::level::off};
  Logger().set_level(kLevels[static_cast<int>(level)]);
}

}  // namespace fishmocap
