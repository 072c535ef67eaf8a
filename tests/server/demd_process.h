// Real processes for the service tests: `demd serve` as a child on a free loopback port (port 0
// and --port-file), optionally with extra flags and environment (DEMD_FAILPOINT), and the real
// `demctl`. DEMD_PATH and DEMCTL_PATH come from tests/CMakeLists.txt.
#pragma once

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <future>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include "tests/server/test_util.h"

namespace dem {

class DemdProcess {
 public:
  // `env`: "NAME=value" entries added to the child's environment; `fsize_limit`: RLIMIT_FSIZE of
  // the child in bytes (0: none), a full disk without mounting one.
  DemdProcess(const std::string& data_dir, int workers, std::vector<std::string> extra_args = {},
              std::vector<std::string> env = {}, rlim_t fsize_limit = 0) {
    port_file_ = data_dir + "/port";
    log_ = data_dir + "/demd.log";
    std::filesystem::create_directories(data_dir);
    std::filesystem::remove(port_file_);
    pid_ = fork();
    if (pid_ == 0) {
      freopen(log_.c_str(), "a", stdout);
      freopen(log_.c_str(), "a", stderr);
      for (const std::string& e : env) putenv(const_cast<char*>(e.c_str()));
      if (fsize_limit > 0) {
        const rlimit limit{fsize_limit, fsize_limit};
        setrlimit(RLIMIT_FSIZE, &limit);
      }
      const std::string w = std::to_string(workers);
      std::vector<const char*> argv = {DEMD_PATH,   "serve",   "--data-dir",  data_dir.c_str(),
                                       "--workers", w.c_str(), "--port-file", port_file_.c_str()};
      // Loopback on a free port unless the test listens elsewhere.
      if (std::find(extra_args.begin(), extra_args.end(), "--listen") == extra_args.end()) {
        argv.push_back("--listen");
        argv.push_back("127.0.0.1:0");
      }
      for (const std::string& a : extra_args) argv.push_back(a.c_str());
      argv.push_back(nullptr);
      execv(DEMD_PATH, const_cast<char* const*>(argv.data()));
      _exit(127);
    }
    testing::WaitFor([&] { return std::filesystem::exists(port_file_); }, std::chrono::seconds(30));
    std::ifstream(port_file_) >> port_;
  }
  ~DemdProcess() { Stop(); }
  DemdProcess(const DemdProcess&) = delete;
  DemdProcess& operator=(const DemdProcess&) = delete;

  // SIGTERM and wait; returns the wait status.
  int Stop() { return Signal(SIGTERM); }
  // kill -9 and wait: nothing of demd runs after this.
  int Kill() { return Signal(SIGKILL); }
  // Loopback: also how a test reaches a demd that listens on every address.
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  // The log so far (stdout and stderr).
  std::string Log() const {
    std::ifstream in(log_);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }

 private:
  int Signal(int sig) {
    if (pid_ <= 0) return status_;
    kill(pid_, sig);
    waitpid(pid_, &status_, 0);
    pid_ = -1;
    return status_;
  }
  std::string port_file_, log_;
  pid_t pid_ = -1;
  int port_ = 0;
  int status_ = -1;
};

struct CommandResult {
  int exit_code;
  std::string out;
};

// Runs a shell command, capturing stdout (stderr to the test log).
inline CommandResult RunCommand(const std::string& cmd) {
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

// Without the trailing newlines and spaces (a job id printed by `demctl submit`).
inline std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

// Runs demctl with `args` against `server`.
inline CommandResult Demctl(const std::string& server, const std::string& args) {
  return RunCommand(std::string(DEMCTL_PATH) + " --server " + server + " " + args);
}

// grpc.health.v1.Health/Check for the whole server, by hand (no generated health stubs here): the
// request is empty, the answer field 1 is the status. 1 SERVING, 2 NOT_SERVING, -1 no answer.
inline int HealthStatus(const std::string& address) {
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  grpc::Slice empty(std::string{});  // HealthCheckRequest{service: ""} is zero bytes
  grpc::ByteBuffer request(&empty, 1), response;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &response,
                 [&](grpc::Status s) { done.set_value(s); });
  if (!done.get_future().get().ok()) return -1;
  std::vector<grpc::Slice> slices;
  if (!response.Dump(&slices).ok()) return -1;
  std::string bytes;
  for (const grpc::Slice& s : slices)
    bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  return bytes.size() == 2 && bytes[0] == 0x08 ? bytes[1] : (bytes.empty() ? 0 : -1);
}

}  // namespace dem
