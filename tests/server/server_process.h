#pragma once
// A Vantage server binary run as a subprocess for integration tests: on
// 127.0.0.1 with OS-chosen ports (read from its --port-file), its output in
// DIR/NAME.log, stopped by the test (SIGTERM, then SIGKILL after a timeout)
// and killed with the test process (PR_SET_PDEATHSIG). /metrics is scraped
// over loopback.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

namespace vantage::testing {

inline std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

class ServerProcess {
 public:
  // `binary` of the server; `args` after --port-file (and --listen
  // 127.0.0.1:0 and --metrics-listen 127.0.0.1:0 unless `args` sets them).
  ServerProcess(const std::string& binary, const std::vector<std::string>& args, const std::string& dir,
                const std::string& name)
      : port_file_(dir + "/" + name + ".port.json"), log_(dir + "/" + name + ".log") {
    namespace fs = std::filesystem;
    if (binary.empty() || !fs::exists(binary)) {
      ADD_FAILURE() << "no server binary '" << binary << "'";
      return;
    }
    fs::remove(port_file_);
    std::vector<std::string> argv = {binary, "--port-file", port_file_};
    if (std::find(args.begin(), args.end(), "--listen") == args.end()) argv.insert(argv.end(), {"--listen", "127.0.0.1:0"});
    if (std::find(args.begin(), args.end(), "--metrics-listen") == args.end())
      argv.insert(argv.end(), {"--metrics-listen", "127.0.0.1:0"});
    argv.insert(argv.end(), args.begin(), args.end());
    const pid_t parent = getpid();
    pid_ = fork();
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlive the test
      if (getppid() != parent) _exit(127);
      FILE* log = std::fopen(log_.c_str(), "w");
      if (log) {
        dup2(fileno(log), 1);
        dup2(fileno(log), 2);
      }
      std::vector<char*> cargv;
      for (auto& a : argv) cargv.push_back(a.data());
      cargv.push_back(nullptr);
      execv(binary.c_str(), cargv.data());
      _exit(127);
    }
    // The port file appears once the gRPC server listens (before it is SERVING).
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < end && !fs::exists(port_file_) && running())
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!fs::exists(port_file_)) {
      ADD_FAILURE() << name << " did not start; log:\n" << ReadFile(log_);
      return;
    }
    const auto j = nlohmann::json::parse(ReadFile(port_file_));
    address_ = j.at("address").get<std::string>();
    metrics_port_ = j.at("metrics_port").get<int>();
  }
  ~ServerProcess() {
    if (pid_ > 0 && exit_code_ < 0) Stop(std::chrono::seconds(10));
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  bool running() {
    if (pid_ <= 0 || exit_code_ >= 0) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      return false;
    }
    return true;
  }
  // SIGTERM, then SIGKILL after `timeout`; the exit code (128 + signal when killed).
  int Stop(std::chrono::milliseconds timeout) {
    if (!running()) return exit_code_;
    kill(pid_, SIGTERM);
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (running() && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (running()) {
      kill(pid_, SIGKILL);
      int status = 0;
      waitpid(pid_, &status, 0);
      exit_code_ = 128 + SIGKILL;
    }
    return exit_code_;
  }

  // SIGKILL, as a crash or an OOM kill would end it; the exit code (128 + 9).
  int Kill() {
    if (!running()) return exit_code_;
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    exit_code_ = 128 + SIGKILL;
    return exit_code_;
  }

  const std::string& address() const { return address_; }
  int port() const {
    const auto colon = address_.rfind(':');
    return colon == std::string::npos ? 0 : std::atoi(address_.c_str() + colon + 1);
  }
  std::string log() const { return ReadFile(log_); }

  // GET /metrics over loopback.
  std::string Metrics() const {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(metrics_port_));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    timeval tv{5, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    std::string out;
    if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
      const std::string req = "GET /metrics HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
      if (send(fd, req.data(), req.size(), 0) == static_cast<ssize_t>(req.size())) {
        char buf[4096];
        for (ssize_t n; (n = recv(fd, buf, sizeof buf, 0)) > 0;) out.append(buf, static_cast<size_t>(n));
      }
    }
    close(fd);
    return out;
  }
  // The value of one sample ("name{labels}"), or -1 when absent.
  double Metric(const std::string& sample) const {
    const std::string m = Metrics();
    const auto at = m.find("\n" + sample + " ");
    if (at == std::string::npos) return -1;
    return std::strtod(m.c_str() + at + sample.size() + 2, nullptr);
  }

 private:
  std::string port_file_, log_, address_;
  int metrics_port_ = 0;
  pid_t pid_ = -1;
  int exit_code_ = -1;
};

}  // namespace vantage::testing
