// How navd's library code reports events without printing: a LogFn the caller installs (navd
// routes it to spdlog on stderr, which journald collects under systemd; tests collect lines).
// Thread safety: a LogFn may be called from any thread of the component it was given to; the
// caller's function must be thread safe.
#pragma once

#include <functional>
#include <string>
#include <string_view>

#include "libmap/core/status.h"

namespace vmap {

enum class LogLevel { kDebug, kInfo, kWarn, kError };

using LogFn = std::function<void(LogLevel level, const std::string& message)>;

// "debug", "info", "warn", "error".
const char* LogLevelName(LogLevel level);
// Accepts debug, info, warn/warning, error (any case); "off" is the caller's business.
StatusOr<LogLevel> ParseLogLevel(std::string_view text);

// Calls `log` when it is set.
inline void Log(const LogFn& log, LogLevel level, const std::string& message) {
  if (log) log(level, message);
}

}  // namespace vmap
