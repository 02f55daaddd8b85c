#pragma once
// Test fixture: a real MQTT broker, Debian's `mosquitto`, on a free 127.0.0.1 port with a config
// generated in a temporary directory (no system service, no persistence). The node tests start
// theirs the same way (tests/vda5050/broker.mjs writes the same config). Optionally with a
// password file (mosquitto_passwd), for the credential tests. stop()/start() again on the same
// port drop and bring back every client's connection.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

extern char** environ;

namespace agv::test {

class MosquittoBroker {
 public:
  static constexpr const char* kBinary = "/usr/sbin/mosquitto";
  static bool available() { return ::access(kBinary, X_OK) == 0; }

  /// `user`/`password` non-empty: anonymous clients are refused.
  explicit MosquittoBroker(std::string user = "", std::string password = "") {
    char tmpl[] = "/tmp/agv-mosquitto-XXXXXX";
    dir_ = ::mkdtemp(tmpl);
    port_ = free_port();
    std::ofstream conf(dir_ + "/mosquitto.conf");
    conf << "listener " << port_ << " 127.0.0.1\n"
         << "persistence false\n"
         << "log_dest file " << dir_ << "/mosquitto.log\n"
         << "log_type error\nlog_type warning\nlog_type notice\n";
    // As root, mosquitto drops to the user `mosquitto`, who cannot read this private directory.
    if (::geteuid() == 0) conf << "user root\n";
    if (user.empty()) {
      conf << "allow_anonymous true\n";
    } else {
      const std::string cmd = "mosquitto_passwd -c -b " + dir_ + "/passwd " + user + " " +
                              password + " >/dev/null 2>&1";
      EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
      conf << "allow_anonymous false\npassword_file " << dir_ << "/passwd\n";
    }
    conf.close();
    start();
  }
  ~MosquittoBroker() {
    stop();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  MosquittoBroker(const MosquittoBroker&) = delete;
  MosquittoBroker& operator=(const MosquittoBroker&) = delete;

  int port() const { return port_; }
  std::string url() const { return "mqtt://127.0.0.1:" + std::to_string(port_); }

  /// Starts the broker and waits until it accepts connections (at most 5 s).
  void start() {
    std::string conf = dir_ + "/mosquitto.conf";
    char* argv[] = {const_cast<char*>(kBinary), const_cast<char*>("-c"), conf.data(), nullptr};
    ASSERT_EQ(::posix_spawn(&pid_, kBinary, nullptr, nullptr, argv, environ), 0);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (!accepts() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ASSERT_TRUE(accepts()) << "mosquitto did not listen on " << port_;
  }
  /// Stops it (SIGKILL: clients see a broken connection, as when a broker host dies).
  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }

 private:
  static int free_port() {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    ::close(fd);
    return ntohs(a.sin_port);
  }
  bool accepts() const {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port_));
    const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    ::close(fd);
    return ok;
  }

  std::string dir_;
  int port_ = 0;
  pid_t pid_ = -1;
};

}  // namespace agv::test
