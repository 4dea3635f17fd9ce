#include "libmap/daemon/spdlog_sink.h"

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <cstdlib>

namespace vmap {
namespace {

spdlog::level::level_enum ToSpdlog(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug:
      return spdlog::level::debug;
    case LogLevel::kInfo:
      return spdlog::level::info;
    case LogLevel::kWarn:
      return spdlog::level::warn;
    case LogLevel::kError:
      return spdlog::level::err;
  }
  return spdlog::level::info;
}

// sd-daemon(3) priorities.
const char* JournalPrefix(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug:
      return "<7>";
    case LogLevel::kInfo:
      return "<6>";
    case LogLevel::kWarn:
      return "<4>";
    case LogLevel::kError:
      return "<3>";
  }
  return "<6>";
}

}  // namespace

std::shared_ptr<spdlog::logger> MakeNavdLogger(LogLevel level) {
  auto sink = std::make_shared<spdlog::sinks::stderr_sink_mt>();
  auto logger = std::make_shared<spdlog::logger>("navd", sink);  // not registered: no global state
  const bool journal = std::getenv("JOURNAL_STREAM") != nullptr;
  logger->set_pattern(journal ? "%v" : "%Y-%m-%d %H:%M:%S.%e [%l] %v");
  logger->set_level(ToSpdlog(level));
  logger->flush_on(spdlog::level::debug);
  return logger;
}

LogFn SpdlogLogFn(std::shared_ptr<spdlog::logger> logger) {
  const bool journal = std::getenv("JOURNAL_STREAM") != nullptr;
  return [logger = std::move(logger), journal](LogLevel level, const std::string& message) {
    if (journal) {
      logger->log(ToSpdlog(level), "{}{}", JournalPrefix(level), message);
    } else {
      logger->log(ToSpdlog(level), "{}", message);
    }
  };
}

}  // namespace vmap
