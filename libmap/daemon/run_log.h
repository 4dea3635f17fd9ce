// Navigation run records (issue 7: "navigation runs are recorded in the map database or a run
// file next to it: start, end, result, per-frame log"). navd writes one JSON-lines file per run
// into a folder beside the map, MAP.db.runs/, named START-ROUTE.jsonl (START is UTC,
// 20261212T220514Z). Lines, in order:
//   {"type":"start","version":1,"route":R,"map":M,"robot":..,"camera":..,"started_at":ISO}
//   {"type":"frame","t":s,"frame":i,"state":"localized"|"lost"|"end","prev_key":id|null,
//    "next_key":id|null,"v":m/s,"omega":rad/s,"odometry":[x,y,theta]}       one per frame
//   {"type":"stop","t":s,"reason":StopReasonName,"detail":text}             each safety stop
//   {"type":"end","ended_at":ISO,"result":"success"|"failed"|"stopped","reason":..,
//    "frames":n,"distance_m":d}
// Every line is flushed when written, so a crashed run keeps its log; a file without an end line
// lists as result "interrupted". `t` is seconds since the run started.
// Thread safety: a RunLogWriter is used by one thread; ListRuns is a pure reader.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/daemon/safety.h"

namespace vmap {

// MAP.db -> MAP.db.runs
std::filesystem::path RunsDirFor(const std::filesystem::path& map_path);

struct RunStartInfo {
  std::filesystem::path map_path;
  std::string route;
  std::string robot;   // the robot's Name()
  std::string camera;  // the camera's Name()
};

struct RunFrameLog {
  double time = 0.0;  // s since the run started
  int64_t frame = 0;
  std::string state = "localized";  // "localized", "lost" or "end"
  std::optional<int64_t> prev_key, next_key;
  double v = 0.0, omega = 0.0;
  Pose2 odometry;
};

class RunLogWriter {
 public:
  // Creates MAP.db.runs/ when missing and the run's file (never overwrites one).
  static StatusOr<std::unique_ptr<RunLogWriter>> Create(const RunStartInfo& info);
  ~RunLogWriter();  // a writer destroyed without End leaves an "interrupted" run
  RunLogWriter(const RunLogWriter&) = delete;
  RunLogWriter& operator=(const RunLogWriter&) = delete;

  Status Frame(const RunFrameLog& frame);
  Status Stop(const StopEvent& stop);
  // result: "success", "failed" or "stopped"; reason: a StopReasonName or free text.
  Status End(const std::string& result, const std::string& reason, double distance_m);
  const std::filesystem::path& path() const { return path_; }

 private:
  RunLogWriter(std::filesystem::path path, std::ofstream out);
  Status WriteLine(const std::string& line);

  const std::filesystem::path path_;
  std::ofstream out_;
  int64_t frames_ = 0;
  bool ended_ = false;
};

struct RunSummary {
  std::filesystem::path path;
  std::string route;
  std::string robot;
  std::string started_at;
  std::string ended_at;  // empty when interrupted
  std::string result;    // "success", "failed", "stopped" or "interrupted"
  std::string reason;
  int64_t frames = 0;  // frame lines in the file
  int64_t stops = 0;
  double distance_m = 0.0;
};

// The runs recorded beside `map_path`, oldest first; empty when there is no runs folder.
// Corruption naming the file and line for a damaged line (a torn last line of a crashed run is
// ignored).
StatusOr<std::vector<RunSummary>> ListRuns(const std::filesystem::path& map_path);

}  // namespace vmap
