// Navigation run records (issue 7: "navigation runs are recorded in the map database or a run
// file next to it: start, end, result, per-frame log"). navd writes one JSON-lines file per run
// into a folder beside the map, MAP.db.runs/, named START-ROUTE.jsonl (START is UTC,
// 20261212T220514Z). Lines, in order:
//   {"type":"start","version":1,"route":R,"map":M,"robot":..,"camera":..,"started_at":ISO}
//   {"type":"frame","t":s,"frame":i,"state":"localized"|"lost"|"end"|"failed","prev_key":id|null,
//    "next_key":id|null,"v":m/s,"omega":rad/s,"odometry":[x,y,theta],
//    "held":bool,"switched":bool,"omega_law":rad/s,"lines":n,"points":n,"ms":ms}  one per frame
//    (v and omega as sent to the robot; held: a safety stop or a pause held it still)
//   {"type":"stop","t":s,"reason":StopReasonName,"detail":text}             each safety stop
//   {"type":"end","ended_at":ISO,"result":"success"|"failed"|"stopped","reason":..,
//    "frames":n,"distance_m":d}
// Every line is flushed when written, so a crashed run keeps its log; a file without an end line
// lists as result "interrupted". `t` is seconds since the run started (given by the caller); START,
// started_at and ended_at are read from the writer's clock (the machine's by default). ListRuns
// (libmap/ops/inspect.h, for `mapctl inspect`) reads them back.
// Thread safety: a RunLogWriter is used by one thread.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "libmap/core/clock.h"
#include "libmap/core/status.h"
#include "libmap/core/types.h"
#include "libmap/daemon/safety.h"
#include "libmap/ops/inspect.h"  // RunsDirFor, RunSummary and ListRuns, the reader of these files

namespace vmap {

struct RunStartInfo {
  std::filesystem::path map_path;
  std::string route;
  std::string robot;   // the robot's Name()
  std::string camera;  // the camera's Name()
};

struct RunFrameLog {
  double time = 0.0;  // s since the run started
  int64_t frame = 0;
  std::string state = "localized";  // "localized", "lost", "end" or "failed"
  std::optional<int64_t> prev_key, next_key;
  double v = 0.0, omega = 0.0;  // sent to the robot
  Pose2 odometry;
  bool held = false;        // the robot was held still (pause or a safety stop)
  bool switched = false;    // I_P, I_N moved forward on this frame
  double omega_law = 0.0;   // rad/s, as the control law gave it
  int lines = 0, points = 0;  // features the law used
  double ms = 0.0;          // processing time of the frame
};

class RunLogWriter {
 public:
  // Creates MAP.db.runs/ when missing and the run's file (never overwrites one: a second run
  // that starts in the same second of the same route gets START-ROUTE-2.jsonl). `clock`: not
  // owned, outlives the writer; null: the machine's clock.
  static StatusOr<std::unique_ptr<RunLogWriter>> Create(const RunStartInfo& info,
                                                        TimeSource* clock = nullptr);
  ~RunLogWriter();  // a writer destroyed without End leaves an "interrupted" run
  RunLogWriter(const RunLogWriter&) = delete;
  RunLogWriter& operator=(const RunLogWriter&) = delete;

  Status Frame(const RunFrameLog& frame);
  Status Stop(const StopEvent& stop);
  // result: "success", "failed" or "stopped"; reason: a StopReasonName or free text.
  Status End(const std::string& result, const std::string& reason, double distance_m);
  const std::filesystem::path& path() const { return path_; }

 private:
  RunLogWriter(std::filesystem::path path, std::ofstream out, TimeSource& clock);
  Status WriteLine(const std::string& line);

  const std::filesystem::path path_;
  std::ofstream out_;
  TimeSource& clock_;
  int64_t frames_ = 0;
  bool ended_ = false;
};

}  // namespace vmap
