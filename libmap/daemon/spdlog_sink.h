// navd's log: spdlog on stderr with levels. Under systemd (JOURNAL_STREAM set) lines carry the
// syslog priority prefix journald understands ("<4>stop: ...") and no timestamp (journald adds
// its own); on a terminal or a file they get "2026-12-12 22:05:14.123 [warn] stop: ...".
// Not part of the installed vmap package (it needs spdlog); navd links it.
// Thread safety: the returned LogFn may be called from any thread.
#pragma once

#include <memory>

#include "libmap/daemon/log.h"

namespace spdlog {
class logger;
}

namespace vmap {

// A logger named "navd" writing to stderr at `level` and above.
std::shared_ptr<spdlog::logger> MakeNavdLogger(LogLevel level);
// A LogFn writing to `logger`.
LogFn SpdlogLogFn(std::shared_ptr<spdlog::logger> logger);

}  // namespace vmap
