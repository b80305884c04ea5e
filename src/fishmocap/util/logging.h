// The project logger. Library code logs through these functions only; the CLI
// chooses the level. Messages go to stderr, never to stdout.
#pragma once

#include <spdlog/spdlog.h>

namespace fishmocap {

enum class LogLevel { kDebug, kInfo, kWarning, kError, kOff };

// Sets the level of the project logger (default kInfo).
void SetLogLevel(LogLevel level);

// The project logger (spdlog, colour on a terminal, to stderr).
spdlog::logger& Logger();

template <typename... Args>
void LogDebug(spdlog::format_string_t<Args...> format, Args&&... args) {
  Logger().debug(format, std::forward<Args>(args)...);
}
template <typename... Args>
void LogInfo(spdlog::format_string_t<Args...> format, Args&&... args) {
  Logger().info(format, std::forward<Args>(args)...);
}
template <typename... Args>
void LogWarning(spdlog::format_string_t<Args...> format, Args&&... args) {
  Logger().warn(format, std::forward<Args>(args)...);
}

}  // namespace fishmocap
