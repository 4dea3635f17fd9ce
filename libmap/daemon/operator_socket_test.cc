// The operator socket: a server in the test process and the client, over a Unix socket in the
// test's temporary folder.
#include "libmap/daemon/operator_socket.h"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace vmap {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using C = OperatorRequest::Command;

class OperatorSocketTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // Short: sun_path holds 107 bytes.
    dir_ = fs::path("/tmp") / ("vmap_op_" + std::to_string(::getpid()) + "_" +
                               ::testing::UnitTest::GetInstance()->current_test_info()->name())
                                  .substr(0, 40);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = dir_ / "navd.sock";
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::unique_ptr<OperatorServer> StartServer(OperatorMailbox& mailbox) {
    auto server =
        OperatorServer::Start({path_}, [&](const OperatorRequest& r) { return mailbox.Handle(r); });
    EXPECT_TRUE(server.ok()) << server.status().ToString();
    return server.ok() ? std::move(*server) : nullptr;
  }

  fs::path dir_, path_;
};

TEST(OperatorRequestTest, ParsesJsonAndPlainForms) {
  auto r = ParseOperatorRequest(R"({"cmd":"run","route":"corridor"})");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->command, C::kRun);
  EXPECT_EQ(r->route, "corridor");
  r = ParseOperatorRequest("  pause \r");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->command, C::kPause);
  r = ParseOperatorRequest("run lab loop");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->route, "lab loop");
  for (const char* bad : {"", "{", "[1]", R"({"cmd":3})", R"({"cmd":"fly"})", R"({"cmd":"run"})",
                          "run", "status now", R"({"command":"stop"})"}) {
    EXPECT_FALSE(ParseOperatorRequest(bad).ok()) << bad;
  }
  EXPECT_EQ(OperatorRequestToJson({C::kRun, "a"}).dump(), R"({"cmd":"run","route":"a"})");
}

TEST_F(OperatorSocketTest, ClientDrivesStatusPauseResumeStopRun) {
  OperatorMailbox mailbox;
  NavdStatus published;
  published.state = "running";
  published.route = "corridor";
  published.prev_key = 12;
  published.next_key = 13;
  published.v = 0.3;
  published.omega = -0.05;
  published.battery_volts = 12.9;
  published.last_stop_reason = "obstacle";
  published.last_stop_detail = "obstacle 0.30 m ahead";
  mailbox.Publish(published);
  auto server = StartServer(mailbox);
  ASSERT_TRUE(server);

  struct stat st {};
  ASSERT_EQ(::stat(path_.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0600u);

  auto status = OperatorCall(path_, {C::kStatus, ""});
  ASSERT_TRUE(status.ok()) << status.status().ToString();
  EXPECT_EQ((*status)["ok"], true);
  auto s = NavdStatus::FromJson((*status)["status"]);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->state, "running");
  EXPECT_EQ(s->route, "corridor");
  EXPECT_EQ(s->prev_key, 12);
  EXPECT_EQ(s->next_key, 13);
  EXPECT_DOUBLE_EQ(s->v, 0.3);
  EXPECT_DOUBLE_EQ(s->omega, -0.05);
  EXPECT_DOUBLE_EQ(s->battery_volts, 12.9);
  EXPECT_EQ(s->last_stop_reason, "obstacle");

  for (const OperatorRequest& r :
       {OperatorRequest{C::kPause, ""}, OperatorRequest{C::kResume, ""},
        OperatorRequest{C::kStop, ""}, OperatorRequest{C::kRun, "lab"}}) {
    auto reply = OperatorCall(path_, r);
    ASSERT_TRUE(reply.ok()) << reply.status().ToString();
    EXPECT_EQ((*reply)["ok"], true) << reply->dump();
  }
  // The loop sees the commands in order.
  std::vector<std::string> seen;
  while (auto c = mailbox.commands().TryPop())
    seen.push_back(OperatorCommandName(c->command) + (c->route.empty() ? "" : " " + c->route));
  EXPECT_EQ(seen, (std::vector<std::string>{"pause", "resume", "stop", "run lab"}));

  server->Stop();
  EXPECT_FALSE(fs::exists(path_));  // the socket file is removed
  auto gone = OperatorCall(path_, {C::kStatus, ""});
  ASSERT_FALSE(gone.ok());
  EXPECT_EQ(gone.status().code(), StatusCode::kNotFound);
  EXPECT_NE(gone.status().message().find("is navd running?"), std::string::npos);
}

TEST_F(OperatorSocketTest, MalformedLinesGetAnErrorAndTheServerLivesOn) {
  OperatorMailbox mailbox;
  auto server = StartServer(mailbox);
  ASSERT_TRUE(server);
  for (const char* bad : {"{not json", R"({"cmd":"dance"})", "[]", R"({"cmd":"run"})"}) {
    auto reply = OperatorCallRaw(path_, bad);
    ASSERT_TRUE(reply.ok()) << reply.status().ToString();
    const json j = json::parse(*reply);
    EXPECT_EQ(j["ok"], false) << *reply;
    EXPECT_TRUE(j["error"].is_string());
  }
  // Several lines on one connection, a bad one in the middle: each gets its reply.
  {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path_.c_str(), sizeof(addr.sun_path) - 1);
    ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    const std::string lines = "status\n\x01\x02 garbage\n{\"cmd\":\"status\"}\n";
    ASSERT_EQ(::write(fd, lines.data(), lines.size()), static_cast<ssize_t>(lines.size()));
    std::string in;
    char buf[4096];
    while (std::count(in.begin(), in.end(), '\n') < 3) {
      const ssize_t n = ::read(fd, buf, sizeof(buf));
      ASSERT_GT(n, 0);
      in.append(buf, static_cast<size_t>(n));
    }
    std::stringstream ss(in);
    std::string l1, l2, l3;
    std::getline(ss, l1);
    std::getline(ss, l2);
    std::getline(ss, l3);
    EXPECT_EQ(json::parse(l1)["ok"], true);
    EXPECT_EQ(json::parse(l2)["ok"], false);
    EXPECT_EQ(json::parse(l3)["ok"], true);
    // A client that hangs up mid-line does not hurt the server.
    const std::string partial = "{\"cmd\":\"sta";
    ASSERT_EQ(::write(fd, partial.data(), partial.size()), static_cast<ssize_t>(partial.size()));
    ::close(fd);
  }
  // An over-long line is refused.
  auto reply = OperatorCallRaw(path_, std::string(10000, 'x'));
  ASSERT_TRUE(reply.ok()) << reply.status().ToString();
  EXPECT_NE(reply->find("longer than"), std::string::npos);
  auto status = OperatorCall(path_, {C::kStatus, ""});
  ASSERT_TRUE(status.ok()) << status.status().ToString();
  EXPECT_EQ((*status)["ok"], true);
  EXPECT_EQ(mailbox.commands().size(), 0u);
}

TEST_F(OperatorSocketTest, StaleSocketIsReplacedLiveOneIsRefused) {
  {
    // A socket file left by a dead navd.
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path_.c_str(), sizeof(addr.sun_path) - 1);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    ::close(fd);
  }
  OperatorMailbox mailbox;
  auto server = StartServer(mailbox);
  ASSERT_TRUE(server);
  auto second =
      OperatorServer::Start({path_}, [&](const OperatorRequest& r) { return mailbox.Handle(r); });
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), StatusCode::kAlreadyExists);
  EXPECT_TRUE(OperatorCall(path_, {C::kStatus, ""}).ok());  // the first still serves

  const fs::path file = dir_ / "plain";
  std::ofstream(file) << "x";
  auto not_socket =
      OperatorServer::Start({file}, [&](const OperatorRequest& r) { return mailbox.Handle(r); });
  ASSERT_FALSE(not_socket.ok());
  EXPECT_NE(not_socket.status().message().find("not a socket"), std::string::npos);
  EXPECT_TRUE(fs::exists(file));  // never removed
}

TEST_F(OperatorSocketTest, FullCommandQueueAnswersBusy) {
  OperatorMailbox mailbox(2);
  auto server = StartServer(mailbox);
  ASSERT_TRUE(server);
  EXPECT_EQ((*OperatorCall(path_, {C::kPause, ""}))["ok"], true);
  EXPECT_EQ((*OperatorCall(path_, {C::kResume, ""}))["ok"], true);
  auto busy = OperatorCall(path_, {C::kStop, ""});
  ASSERT_TRUE(busy.ok());
  EXPECT_EQ((*busy)["ok"], false);
  EXPECT_NE((*busy)["error"].get<std::string>().find("busy"), std::string::npos);
}

}  // namespace
}  // namespace vmap
