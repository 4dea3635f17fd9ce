// The operator socket of navd (issue 7): a Unix domain socket (mode 0600, path from the
// configuration) speaking JSON lines. Each request is one line, a JSON object with a "cmd":
//   {"cmd":"status"}                 -> {"ok":true,"status":{state, route, prev_key (I_P),
//                                        next_key (I_N), v, omega, battery_volts,
//                                        last_stop_reason, last_stop_detail}}
//   {"cmd":"pause"} {"cmd":"resume"} {"cmd":"stop"}
//   {"cmd":"run","route":"NAME"}     -> {"ok":true} or {"ok":false,"error":"..."}
// (the plain words `status`, `pause`, `resume`, `stop`, `run NAME` are accepted too, for socat).
// A malformed line gets {"ok":false,"error":...} and the connection stays open.
//
// OperatorServer runs one thread (started by Start, joined by Stop/the destructor) that accepts
// clients and calls the handler for each request on that thread. OperatorMailbox is the handler
// navd uses: status from the latest published snapshot, commands queued (bounded) for the
// navigation loop. OperatorCall is the client (`navd status`, `navd stop`, ...).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <thread>

#include "libmap/camera/bounded_queue.h"
#include "libmap/core/status.h"
#include "libmap/daemon/log.h"

namespace vmap {

struct OperatorRequest {
  enum class Command { kStatus, kPause, kResume, kStop, kRun };
  Command command = Command::kStatus;
  std::string route;  // kRun only
};

// "status", "pause", "resume", "stop", "run".
const char* OperatorCommandName(OperatorRequest::Command command);
// InvalidArgument saying what is wrong with the line.
StatusOr<OperatorRequest> ParseOperatorRequest(std::string_view line);
nlohmann::json OperatorRequestToJson(const OperatorRequest& request);

// What `navd status` shows.
struct NavdStatus {
  std::string state = "idle";  // idle, running, paused, stopped, recording, error
  std::string route;
  std::optional<int64_t> prev_key;  // I_P key image id
  std::optional<int64_t> next_key;  // I_N key image id
  double v = 0.0;                   // last commanded, m/s
  double omega = 0.0;               // last commanded, rad/s
  double battery_volts = 0.0;
  std::string last_stop_reason;  // StopReasonName, "" before any stop
  std::string last_stop_detail;

  nlohmann::json ToJson() const;
  static StatusOr<NavdStatus> FromJson(const nlohmann::json& j);
};

// Answers one request with a JSON object holding "ok". Called on the server thread.
using OperatorHandler = std::function<nlohmann::json(const OperatorRequest&)>;

struct OperatorServerOptions {
  std::filesystem::path path;
  int max_clients = 8;           // more are answered with an error and closed
  size_t max_line_bytes = 4096;  // a longer line is an error and closes that client
};

class OperatorServer {
 public:
  // Creates the socket (mode 0600; a stale socket file of a dead navd is replaced; a live one
  // is AlreadyExists) and starts the server thread. The handler must outlive the server.
  static StatusOr<std::unique_ptr<OperatorServer>> Start(OperatorServerOptions options,
                                                         OperatorHandler handler, LogFn log = {});
  ~OperatorServer();  // Stop()
  OperatorServer(const OperatorServer&) = delete;
  OperatorServer& operator=(const OperatorServer&) = delete;

  // Stops the thread, closes every client and removes the socket file. Idempotent.
  void Stop();
  const std::filesystem::path& path() const { return options_.path; }

 private:
  OperatorServer(OperatorServerOptions options, OperatorHandler handler, LogFn log, int listen_fd,
                 int wake_fd);
  void Run();

  const OperatorServerOptions options_;
  const OperatorHandler handler_;
  const LogFn log_;
  int listen_fd_ = -1;         // owned; closed by Stop after the thread is joined
  int wake_fd_ = -1;           // eventfd: wakes the thread for Stop
  uint64_t socket_inode_ = 0;  // the file we created, so Stop never removes a successor's
  std::thread thread_;         // started by Start, joined by Stop
};

// The handler of a navd process: the loop publishes its status; requests other than status
// are queued for it (at most `capacity`; a full queue answers "busy").
// Thread safety: Handle runs on the server thread, Publish/commands() on the loop's thread.
class OperatorMailbox {
 public:
  explicit OperatorMailbox(size_t capacity = 16) : commands_(capacity) {}
  void Publish(const NavdStatus& status);
  NavdStatus status() const;
  nlohmann::json Handle(const OperatorRequest& request);
  // The loop pops commands from here (PopFor / TryPop).
  BoundedQueue<OperatorRequest>& commands() { return commands_; }

 private:
  mutable std::mutex mutex_;
  NavdStatus status_;  // guarded by mutex_
  BoundedQueue<OperatorRequest> commands_;
};

// Sends one request and waits up to timeout_ms for the reply line. NotFound / IoError name the
// socket when no navd listens there.
StatusOr<nlohmann::json> OperatorCall(const std::filesystem::path& socket_path,
                                      const OperatorRequest& request, int timeout_ms = 2000);
// The same with a raw line (tests send malformed ones).
StatusOr<std::string> OperatorCallRaw(const std::filesystem::path& socket_path,
                                      const std::string& line, int timeout_ms = 2000);

}  // namespace vmap
