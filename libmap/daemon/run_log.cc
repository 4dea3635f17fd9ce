#include "libmap/daemon/run_log.h"

#include <chrono>
#include <ctime>
#include <nlohmann/json.hpp>

namespace vmap {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string Utc(TimeSource::WallTime when, const char* format) {
  const std::time_t t = std::chrono::system_clock::to_time_t(when);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), format, &tm);
  return buf;
}

json Key(const std::optional<int64_t>& k) { return k ? json(*k) : json(nullptr); }

std::string SafeName(const std::string& route) {
  std::string s = route.empty() ? "run" : route;
  for (char& c : s) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') c = '_';
  }
  return s.substr(0, 64);
}

}  // namespace

StatusOr<std::unique_ptr<RunLogWriter>> RunLogWriter::Create(const RunStartInfo& info,
                                                             TimeSource* clock) {
  TimeSource& time = ClockOrSteady(clock);
  const TimeSource::WallTime started = time.WallNow();  // one reading: name and started_at agree
  const fs::path dir = RunsDirFor(info.map_path);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return IoError(dir.string() + ": cannot create the runs folder: " + ec.message());
  const std::string stem = Utc(started, "%Y%m%dT%H%M%SZ") + "-" + SafeName(info.route);
  fs::path path = dir / (stem + ".jsonl");
  for (int i = 2; fs::exists(path, ec); ++i)
    path = dir / (stem + "-" + std::to_string(i) + ".jsonl");
  std::ofstream out(path, std::ios::out | std::ios::trunc);
  if (!out) return IoError(path.string() + ": cannot create the run file");
  auto writer = std::unique_ptr<RunLogWriter>(new RunLogWriter(path, std::move(out), time));
  const json start = {{"type", "start"},
                      {"version", 1},
                      {"route", info.route},
                      {"map", info.map_path.string()},
                      {"robot", info.robot},
                      {"camera", info.camera},
                      {"started_at", Utc(started, "%Y-%m-%dT%H:%M:%SZ")}};
  VMAP_RETURN_IF_ERROR(writer->WriteLine(start.dump()));
  return writer;
}

RunLogWriter::RunLogWriter(fs::path path, std::ofstream out, TimeSource& clock)
    : path_(std::move(path)), out_(std::move(out)), clock_(clock) {}

RunLogWriter::~RunLogWriter() = default;

Status RunLogWriter::WriteLine(const std::string& line) {
  out_ << line << '\n';
  out_.flush();
  if (!out_) return IoError(path_.string() + ": cannot write the run log");
  return Status::Ok();
}

Status RunLogWriter::Frame(const RunFrameLog& f) {
  ++frames_;
  const json j = {{"type", "frame"},
                  {"t", f.time},
                  {"frame", f.frame},
                  {"state", f.state},
                  {"prev_key", Key(f.prev_key)},
                  {"next_key", Key(f.next_key)},
                  {"v", f.v},
                  {"omega", f.omega},
                  {"odometry", {f.odometry.x, f.odometry.y, f.odometry.theta}},
                  {"held", f.held},
                  {"switched", f.switched},
                  {"omega_law", f.omega_law},
                  {"lines", f.lines},
                  {"points", f.points},
                  {"ms", f.ms}};
  return WriteLine(j.dump());
}

Status RunLogWriter::Stop(const StopEvent& stop) {
  const json j = {{"type", "stop"},
                  {"t", stop.time},
                  {"reason", StopReasonName(stop.reason)},
                  {"detail", stop.detail}};
  return WriteLine(j.dump());
}

Status RunLogWriter::End(const std::string& result, const std::string& reason, double distance_m) {
  if (ended_) return FailedPrecondition(path_.string() + ": the run has already ended");
  ended_ = true;
  const json j = {{"type", "end"},     {"ended_at", Utc(clock_.WallNow(), "%Y-%m-%dT%H:%M:%SZ")},
                  {"result", result},  {"reason", reason},
                  {"frames", frames_}, {"distance_m", distance_m}};
  return WriteLine(j.dump());
}

}  // namespace vmap
