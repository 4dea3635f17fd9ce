#include "libmap/daemon/run_log.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <nlohmann/json.hpp>

namespace vmap {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string UtcNow(const char* format) {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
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

fs::path RunsDirFor(const fs::path& map_path) { return fs::path(map_path.string() + ".runs"); }

StatusOr<std::unique_ptr<RunLogWriter>> RunLogWriter::Create(const RunStartInfo& info) {
  const fs::path dir = RunsDirFor(info.map_path);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return IoError(dir.string() + ": cannot create the runs folder: " + ec.message());
  const std::string stem = UtcNow("%Y%m%dT%H%M%SZ") + "-" + SafeName(info.route);
  fs::path path = dir / (stem + ".jsonl");
  for (int i = 2; fs::exists(path, ec); ++i)
    path = dir / (stem + "-" + std::to_string(i) + ".jsonl");
  std::ofstream out(path, std::ios::out | std::ios::trunc);
  if (!out) return IoError(path.string() + ": cannot create the run file");
  auto writer = std::unique_ptr<RunLogWriter>(new RunLogWriter(path, std::move(out)));
  const json start = {{"type", "start"},
                      {"version", 1},
                      {"route", info.route},
                      {"map", info.map_path.string()},
                      {"robot", info.robot},
                      {"camera", info.camera},
                      {"started_at", UtcNow("%Y-%m-%dT%H:%M:%SZ")}};
  VMAP_RETURN_IF_ERROR(writer->WriteLine(start.dump()));
  return writer;
}

RunLogWriter::RunLogWriter(fs::path path, std::ofstream out)
    : path_(std::move(path)), out_(std::move(out)) {}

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
                  {"odometry", {f.odometry.x, f.odometry.y, f.odometry.theta}}};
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
  const json j = {{"type", "end"},     {"ended_at", UtcNow("%Y-%m-%dT%H:%M:%SZ")},
                  {"result", result},  {"reason", reason},
                  {"frames", frames_}, {"distance_m", distance_m}};
  return WriteLine(j.dump());
}

StatusOr<std::vector<RunSummary>> ListRuns(const fs::path& map_path) {
  std::vector<RunSummary> runs;
  const fs::path dir = RunsDirFor(map_path);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return runs;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_regular_file() && e.path().extension() == ".jsonl") files.push_back(e.path());
  }
  if (ec) return IoError(dir.string() + ": " + ec.message());
  std::sort(files.begin(), files.end());
  for (const fs::path& file : files) {
    std::ifstream in(file);
    if (!in) return IoError(file.string() + ": cannot read");
    RunSummary s;
    s.path = file;
    s.result = "interrupted";
    std::string line;
    std::vector<std::string> lines;
    while (std::getline(in, line)) lines.push_back(line);
    for (size_t i = 0; i < lines.size(); ++i) {
      if (lines[i].empty()) continue;
      const json j = json::parse(lines[i], nullptr, false);
      if (j.is_discarded() || !j.is_object() || !j.contains("type")) {
        if (i + 1 == lines.size()) break;  // torn last line of a crashed run
        return Corruption(file.string() + ":" + std::to_string(i + 1) + ": not a run log line");
      }
      const std::string type = j.value("type", "");
      try {
        if (type == "start") {
          s.route = j.value("route", "");
          s.robot = j.value("robot", "");
          s.started_at = j.value("started_at", "");
        } else if (type == "frame") {
          ++s.frames;
        } else if (type == "stop") {
          ++s.stops;
        } else if (type == "end") {
          s.ended_at = j.value("ended_at", "");
          s.result = j.value("result", "");
          s.reason = j.value("reason", "");
          s.distance_m = j.value("distance_m", 0.0);
        }
      } catch (const json::exception& e) {
        return Corruption(file.string() + ":" + std::to_string(i + 1) + ": " + e.what());
      }
    }
    runs.push_back(std::move(s));
  }
  return runs;
}

}  // namespace vmap
