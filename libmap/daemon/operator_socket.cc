#include "libmap/daemon/operator_socket.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <vector>

namespace vmap {
namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

std::string Errno() { return std::strerror(errno); }

StatusOr<sockaddr_un> Address(const std::filesystem::path& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  const std::string s = path.string();
  if (s.empty()) return InvalidArgument("operator socket: empty path");
  if (s.size() >= sizeof(addr.sun_path)) {
    return InvalidArgument("operator socket " + s + ": path longer than " +
                           std::to_string(sizeof(addr.sun_path) - 1) + " bytes");
  }
  std::memcpy(addr.sun_path, s.data(), s.size());
  return addr;
}

json Error(const std::string& message) { return {{"ok", false}, {"error", message}}; }

std::string Trim(std::string_view s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string_view::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(a, b - a + 1));
}

StatusOr<OperatorRequest::Command> CommandFromName(const std::string& name) {
  using C = OperatorRequest::Command;
  if (name == "status") return C::kStatus;
  if (name == "pause") return C::kPause;
  if (name == "resume") return C::kResume;
  if (name == "stop") return C::kStop;
  if (name == "run") return C::kRun;
  return InvalidArgument("unknown command '" + name +
                         "' (commands: status, pause, resume, stop, run ROUTE)");
}

// Blocking full write with a deadline on a non-blocking socket.
Status WriteAll(int fd, const std::string& bytes, Clock::time_point deadline,
                const std::string& what) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n =
        ::send(fd, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      done += static_cast<size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      const int left = static_cast<int>(
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count());
      if (left <= 0) return IoError(what + ": write timed out");
      pollfd p{fd, POLLOUT, 0};
      ::poll(&p, 1, left);
      continue;
    }
    return IoError(what + ": write failed: " + Errno());
  }
  return Status::Ok();
}

}  // namespace

const char* OperatorCommandName(OperatorRequest::Command command) {
  switch (command) {
    case OperatorRequest::Command::kStatus:
      return "status";
    case OperatorRequest::Command::kPause:
      return "pause";
    case OperatorRequest::Command::kResume:
      return "resume";
    case OperatorRequest::Command::kStop:
      return "stop";
    case OperatorRequest::Command::kRun:
      return "run";
  }
  return "status";
}

StatusOr<OperatorRequest> ParseOperatorRequest(std::string_view raw) {
  const std::string line = Trim(raw);
  if (line.empty()) return InvalidArgument("empty request");
  OperatorRequest r;
  if (line.front() != '{') {
    // The plain form: a command word and, for run, the route name.
    const size_t space = line.find(' ');
    VMAP_ASSIGN_OR_RETURN(r.command, CommandFromName(line.substr(0, space)));
    const std::string arg = space == std::string::npos ? "" : Trim(line.substr(space + 1));
    if (r.command == OperatorRequest::Command::kRun) {
      if (arg.empty()) return InvalidArgument("run needs a route name");
      r.route = arg;
    } else if (!arg.empty()) {
      return InvalidArgument(std::string(OperatorCommandName(r.command)) + " takes no argument");
    }
    return r;
  }
  json j = json::parse(line, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return InvalidArgument("not valid JSON");
  if (!j.is_object()) return InvalidArgument("a request is a JSON object with \"cmd\"");
  if (!j.contains("cmd") || !j["cmd"].is_string())
    return InvalidArgument("missing \"cmd\" (a string)");
  VMAP_ASSIGN_OR_RETURN(r.command, CommandFromName(j["cmd"].get<std::string>()));
  if (r.command == OperatorRequest::Command::kRun) {
    if (!j.contains("route") || !j["route"].is_string() || j["route"].get<std::string>().empty()) {
      return InvalidArgument("run needs \"route\" (a route name)");
    }
    r.route = j["route"].get<std::string>();
  }
  return r;
}

json OperatorRequestToJson(const OperatorRequest& request) {
  json j = {{"cmd", OperatorCommandName(request.command)}};
  if (request.command == OperatorRequest::Command::kRun) j["route"] = request.route;
  return j;
}

json NavdStatus::ToJson() const {
  return {{"state", state},
          {"route", route},
          {"prev_key", prev_key ? json(*prev_key) : json(nullptr)},
          {"next_key", next_key ? json(*next_key) : json(nullptr)},
          {"v", v},
          {"omega", omega},
          {"battery_volts", battery_volts},
          {"last_stop_reason", last_stop_reason},
          {"last_stop_detail", last_stop_detail}};
}

StatusOr<NavdStatus> NavdStatus::FromJson(const json& j) {
  if (!j.is_object()) return InvalidArgument("status is not a JSON object");
  NavdStatus s;
  try {
    s.state = j.value("state", "");
    s.route = j.value("route", "");
    if (j.contains("prev_key") && !j["prev_key"].is_null())
      s.prev_key = j["prev_key"].get<int64_t>();
    if (j.contains("next_key") && !j["next_key"].is_null())
      s.next_key = j["next_key"].get<int64_t>();
    s.v = j.value("v", 0.0);
    s.omega = j.value("omega", 0.0);
    s.battery_volts = j.value("battery_volts", 0.0);
    s.last_stop_reason = j.value("last_stop_reason", "");
    s.last_stop_detail = j.value("last_stop_detail", "");
  } catch (const json::exception& e) {
    return InvalidArgument(std::string("status: ") + e.what());
  }
  return s;
}

StatusOr<std::unique_ptr<OperatorServer>> OperatorServer::Start(OperatorServerOptions options,
                                                                OperatorHandler handler,
                                                                LogFn log) {
  if (!handler) return InvalidArgument("operator socket: no handler");
  VMAP_ASSIGN_OR_RETURN(sockaddr_un addr, Address(options.path));
  const std::string where = "operator socket " + options.path.string();
  struct stat st {};
  if (::lstat(addr.sun_path, &st) == 0) {
    if (!S_ISSOCK(st.st_mode))
      return FailedPrecondition(where + ": the path exists and is not a socket");
    // A socket file: in use by a live navd, or left behind by one that died.
    const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    const bool live =
        probe >= 0 && ::connect(probe, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
    if (probe >= 0) ::close(probe);
    if (live) return AlreadyExists(where + ": another navd is listening there");
    if (::unlink(addr.sun_path) != 0)
      return IoError(where + ": cannot remove the stale socket: " + Errno());
  }
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) return IoError(where + ": socket: " + Errno());
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    const std::string e = Errno();
    ::close(fd);
    return IoError(where + ": bind: " + e);
  }
  // No client can connect before listen(): the mode is 0600 before anyone gets in.
  if (::chmod(addr.sun_path, 0600) != 0 || ::listen(fd, 8) != 0) {
    const std::string e = Errno();
    ::close(fd);
    ::unlink(addr.sun_path);
    return IoError(where + ": " + e);
  }
  const int wake = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake < 0) {
    const std::string e = Errno();
    ::close(fd);
    ::unlink(addr.sun_path);
    return IoError(where + ": eventfd: " + e);
  }
  auto server = std::unique_ptr<OperatorServer>(
      new OperatorServer(std::move(options), std::move(handler), std::move(log), fd, wake));
  if (::stat(addr.sun_path, &st) == 0) server->socket_inode_ = st.st_ino;
  server->thread_ = std::thread([s = server.get()] { s->Run(); });
  Log(server->log_, LogLevel::kInfo,
      "operator socket listening on " + server->options_.path.string());
  return server;
}

OperatorServer::OperatorServer(OperatorServerOptions options, OperatorHandler handler, LogFn log,
                               int listen_fd, int wake_fd)
    : options_(std::move(options)),
      handler_(std::move(handler)),
      log_(std::move(log)),
      listen_fd_(listen_fd),
      wake_fd_(wake_fd) {}

OperatorServer::~OperatorServer() { Stop(); }

void OperatorServer::Stop() {
  if (thread_.joinable()) {
    const uint64_t one = 1;
    [[maybe_unused]] ssize_t n = ::write(wake_fd_, &one, sizeof(one));
    thread_.join();
  }
  if (listen_fd_ >= 0) {
    ::close(listen_fd_);
    listen_fd_ = -1;
    struct stat st {};
    if (::stat(options_.path.c_str(), &st) == 0 && st.st_ino == socket_inode_)
      ::unlink(options_.path.c_str());
  }
  if (wake_fd_ >= 0) {
    ::close(wake_fd_);
    wake_fd_ = -1;
  }
}

void OperatorServer::Run() {
  struct Client {
    int fd;
    std::string in;
    std::string out;
    bool closing = false;  // close once `out` is written
  };
  std::vector<Client> clients;
  auto reply = [&](Client& c, const json& j) { c.out += j.dump() + "\n"; };
  for (;;) {
    std::vector<pollfd> fds;
    fds.push_back({wake_fd_, POLLIN, 0});
    fds.push_back({listen_fd_, POLLIN, 0});
    for (const Client& c : clients) {
      fds.push_back(
          {c.fd, static_cast<short>((c.closing ? 0 : POLLIN) | (c.out.empty() ? 0 : POLLOUT)), 0});
    }
    if (::poll(fds.data(), fds.size(), -1) < 0) {
      if (errno == EINTR) continue;
      Log(log_, LogLevel::kError, "operator socket: poll: " + Errno());
      break;
    }
    if (fds[0].revents) break;
    // Clients first (their indices match fds[2...] only before new ones are accepted).
    for (size_t i = 0; i < clients.size(); ++i) {
      Client& c = clients[i];
      const short ev = fds[i + 2].revents;
      if (ev & POLLOUT) {
        const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
        if (n > 0)
          c.out.erase(0, static_cast<size_t>(n));
        else if (n < 0 && errno != EAGAIN && errno != EINTR)
          c.closing = true, c.out.clear();
      }
      if (ev & (POLLIN | POLLHUP | POLLERR)) {
        char buf[1024];
        const ssize_t n = ::recv(c.fd, buf, sizeof(buf), MSG_DONTWAIT);
        if (n <= 0) {
          if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
            c.closing = true;
            c.out.clear();  // the peer is gone
          }
        } else {
          c.in.append(buf, static_cast<size_t>(n));
          size_t nl;
          while (!c.closing && (nl = c.in.find('\n')) != std::string::npos) {
            const std::string line = c.in.substr(0, nl);
            c.in.erase(0, nl + 1);
            if (Trim(line).empty()) continue;
            auto request = ParseOperatorRequest(line);
            if (!request.ok()) {
              Log(log_, LogLevel::kWarn,
                  "operator socket: bad request: " + request.status().message());
              reply(c, Error(request.status().message()));
              continue;
            }
            if (request->command != OperatorRequest::Command::kStatus) {
              Log(log_, LogLevel::kInfo,
                  std::string("operator: ") + OperatorCommandName(request->command) +
                      (request->route.empty() ? "" : " " + request->route));
            }
            json answer;
            try {
              answer = handler_(*request);
            } catch (const std::exception& e) {
              answer = Error(std::string("internal error: ") + e.what());
            }
            if (!answer.is_object() || !answer.contains("ok"))
              answer = Error("internal error: handler gave no answer");
            reply(c, answer);
          }
          if (c.in.size() > options_.max_line_bytes) {
            reply(c, Error("request longer than " + std::to_string(options_.max_line_bytes) +
                           " bytes"));
            c.in.clear();
            c.closing = true;
          }
        }
      }
    }
    std::erase_if(clients, [](const Client& c) {
      if (c.closing && c.out.empty()) {
        ::close(c.fd);
        return true;
      }
      return false;
    });
    if (fds[1].revents & POLLIN) {
      const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
      if (fd >= 0) {
        if (static_cast<int>(clients.size()) >= options_.max_clients) {
          const std::string busy = Error("too many operator connections").dump() + "\n";
          [[maybe_unused]] ssize_t n =
              ::send(fd, busy.data(), busy.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
          ::close(fd);
        } else {
          clients.push_back({fd, {}, {}, false});
        }
      }
    }
  }
  for (const Client& c : clients) ::close(c.fd);
}

void OperatorMailbox::Publish(const NavdStatus& status) {
  std::lock_guard lock(mutex_);
  status_ = status;
}

NavdStatus OperatorMailbox::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

json OperatorMailbox::Handle(const OperatorRequest& request) {
  if (request.command == OperatorRequest::Command::kStatus)
    return {{"ok", true}, {"status", status().ToJson()}};
  // Commands must never block the server: a loop that does not keep up answers busy.
  if (!commands_.TryPush(request)) return Error("navd is busy; try again");
  return {{"ok", true}, {"queued", OperatorCommandName(request.command)}};
}

StatusOr<std::string> OperatorCallRaw(const std::filesystem::path& socket_path,
                                      const std::string& line, int timeout_ms) {
  VMAP_ASSIGN_OR_RETURN(sockaddr_un addr, Address(socket_path));
  const std::string where = "operator socket " + socket_path.string();
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) return IoError(where + ": socket: " + Errno());
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    if (errno == ENOENT) return NotFound(where + ": no such socket (is navd running?)");
    if (errno == ECONNREFUSED) return IoError(where + ": connection refused (navd is not running)");
    if (errno == EACCES)
      return IoError(where + ": permission denied (the socket is only for navd's user)");
    return IoError(where + ": connect: " + Errno());
  }
  VMAP_RETURN_IF_ERROR(WriteAll(fd, line + "\n", deadline, where));
  std::string in;
  for (;;) {
    const size_t nl = in.find('\n');
    if (nl != std::string::npos) return in.substr(0, nl);
    const int left = static_cast<int>(
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count());
    if (left <= 0)
      return IoError(where + ": no reply within " + std::to_string(timeout_ms) + " ms");
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, left) < 0 && errno != EINTR) return IoError(where + ": poll: " + Errno());
    char buf[4096];
    const ssize_t n = ::recv(fd, buf, sizeof(buf), MSG_DONTWAIT);
    if (n == 0) return IoError(where + ": navd closed the connection without a reply");
    if (n < 0) {
      if (errno == EAGAIN || errno == EINTR) continue;
      return IoError(where + ": read: " + Errno());
    }
    in.append(buf, static_cast<size_t>(n));
  }
}

StatusOr<json> OperatorCall(const std::filesystem::path& socket_path,
                            const OperatorRequest& request, int timeout_ms) {
  VMAP_ASSIGN_OR_RETURN(
      std::string line,
      OperatorCallRaw(socket_path, OperatorRequestToJson(request).dump(), timeout_ms));
  json j = json::parse(line, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return Corruption("operator socket " + socket_path.string() +
                      ": reply is not a JSON object: " + line);
  }
  return j;
}

}  // namespace vmap
