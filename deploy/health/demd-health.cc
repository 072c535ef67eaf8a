// demd-health: a gRPC health probe (grpc.health.v1.Health/Check) for container HEALTHCHECKs and
// monitoring; Debian 12 packages no grpc_health_probe. It needs only libgrpc++ (already in demd's
// runtime image) and no generated code: the request and reply are encoded by hand, they are one
// field each (HealthCheckRequest{string service = 1}, HealthCheckResponse{ServingStatus status =
// 1}).
//
//   demd-health [--addr HOST:PORT] [--ca CA.pem [--cert C.pem --key K.pem] [--server-name NAME]]
//               [--service NAME] [--timeout SECONDS] [--quiet]
//
// Each flag falls back to an environment variable (DEMD_HEALTH_ADDR, _CA, _CERT, _KEY,
// _SERVER_NAME, _SERVICE, _TIMEOUT), so a container sets them once. Default address
// 127.0.0.1:50051, default timeout 3 s, plaintext unless --ca is given. The health service needs no
// token. Prints the status (SERVING, NOT_SERVING, ...) on stdout.
// Exit: 0 SERVING; 1 any other status (NOT_SERVING while demd drains on SIGTERM); 2 usage or
// unreadable file; 3 unreachable or no answer in time; 4 any other RPC error.
//
// Built and installed with demd (deploy/CMakeLists.txt); tested by tests/health_probe_test.sh.
#include <grpcpp/create_channel.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/byte_buffer.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

namespace {

std::string Env(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return (v != nullptr && *v != '\0') ? std::string(v) : fallback;
}

bool ReadFile(const std::string& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream ss;
  ss << in.rdbuf();
  *out = ss.str();
  return true;
}

int Usage() {
  std::cerr << "usage: demd-health [--addr HOST:PORT] [--ca CA.pem [--cert C.pem --key K.pem]"
               " [--server-name NAME]] [--service NAME] [--timeout SECONDS] [--quiet]\n";
  return 2;
}

const char* StatusName(unsigned v) {
  switch (v) {
    case 0: return "UNKNOWN";
    case 1: return "SERVING";
    case 2: return "NOT_SERVING";
    case 3: return "SERVICE_UNKNOWN";
    default: return "UNRECOGNISED";
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string addr = Env("DEMD_HEALTH_ADDR", "127.0.0.1:50051");
  std::string ca = Env("DEMD_HEALTH_CA", "");
  std::string cert = Env("DEMD_HEALTH_CERT", "");
  std::string key = Env("DEMD_HEALTH_KEY", "");
  std::string server_name = Env("DEMD_HEALTH_SERVER_NAME", "");
  std::string service = Env("DEMD_HEALTH_SERVICE", "");
  std::string timeout_s = Env("DEMD_HEALTH_TIMEOUT", "3");
  bool quiet = false;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto value = [&](std::string* dst) {
      if (i + 1 >= argc) return false;
      *dst = argv[++i];
      return true;
    };
    bool ok = true;
    if (a == "--addr") ok = value(&addr);
    else if (a == "--ca") ok = value(&ca);
    else if (a == "--cert") ok = value(&cert);
    else if (a == "--key") ok = value(&key);
    else if (a == "--server-name") ok = value(&server_name);
    else if (a == "--service") ok = value(&service);
    else if (a == "--timeout") ok = value(&timeout_s);
    else if (a == "--quiet" || a == "-q") quiet = true;
    else if (a == "-h" || a == "--help") {
      Usage();
      return 0;
    } else ok = false;
    if (!ok) return Usage();
  }
  char* end = nullptr;
  double timeout = std::strtod(timeout_s.c_str(), &end);
  if (end == timeout_s.c_str() || *end != '\0' || !(timeout > 0)) return Usage();
  if (cert.empty() != key.empty() || (!cert.empty() && ca.empty())) return Usage();

  std::shared_ptr<grpc::ChannelCredentials> creds;
  grpc::ChannelArguments args;
  if (ca.empty()) {
    creds = grpc::InsecureChannelCredentials();
  } else {
    grpc::SslCredentialsOptions o;
    if (!ReadFile(ca, &o.pem_root_certs)) {
      std::cerr << "demd-health: cannot read " << ca << "\n";
      return 2;
    }
    if (!cert.empty()) {
      if (!ReadFile(cert, &o.pem_cert_chain)) {
        std::cerr << "demd-health: cannot read " << cert << "\n";
        return 2;
      }
      if (!ReadFile(key, &o.pem_private_key)) {
        std::cerr << "demd-health: cannot read " << key << "\n";
        return 2;
      }
    }
    creds = grpc::SslCredentials(o);
    // The probe dials 127.0.0.1 inside the container; the certificate names the public host.
    if (!server_name.empty()) args.SetSslTargetNameOverride(server_name);
  }
  auto channel = grpc::CreateCustomChannel(addr, creds, args);

  // HealthCheckRequest: field 1 (service), wire type 2 (length-delimited).
  std::string req;
  if (!service.empty()) {
    if (service.size() > 127) return Usage();
    req.push_back('\x0a');
    req.push_back(static_cast<char>(service.size()));
    req += service;
  }
  grpc::Slice slice(req);
  grpc::ByteBuffer request(&slice, 1);
  grpc::ByteBuffer response;

  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() +
                   std::chrono::milliseconds(static_cast<long long>(timeout * 1000)));
  grpc::CompletionQueue cq;
  grpc::GenericStub stub(channel);
  auto call = stub.PrepareUnaryCall(&ctx, "/grpc.health.v1.Health/Check", request, &cq);
  call->StartCall();
  grpc::Status status;
  call->Finish(&response, &status, reinterpret_cast<void*>(1));
  void* tag = nullptr;
  bool ok = false;
  if (!cq.Next(&tag, &ok) || !ok) {
    std::cerr << "demd-health: completion queue failed\n";
    return 4;
  }
  if (!status.ok()) {
    if (!quiet)
      std::cerr << "demd-health: " << addr << ": " << status.error_message() << " (code "
                << status.error_code() << ")\n";
    if (status.error_code() == grpc::StatusCode::UNAVAILABLE ||
        status.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED)
      return 3;
    if (status.error_code() == grpc::StatusCode::NOT_FOUND) {  // unknown --service
      if (!quiet) std::cout << "SERVICE_UNKNOWN\n";
      return 1;
    }
    return 4;
  }
  grpc::Slice flat;
  std::string body;
  if (response.TrySingleSlice(&flat).ok() || response.DumpToSingleSlice(&flat).ok())
    body.assign(reinterpret_cast<const char*>(flat.begin()), flat.size());
  // HealthCheckResponse: field 1 (status), varint; absent means 0 (UNKNOWN).
  unsigned value = 0;
  for (size_t i = 0; i < body.size();) {
    unsigned char tagbyte = static_cast<unsigned char>(body[i++]);
    unsigned v = 0;
    int shift = 0;
    if ((tagbyte & 7) != 0) break;  // not a varint: not a field this probe knows
    while (i < body.size()) {
      unsigned char b = static_cast<unsigned char>(body[i++]);
      v |= static_cast<unsigned>(b & 0x7f) << shift;
      shift += 7;
      if ((b & 0x80) == 0 || shift > 28) break;
    }
    if ((tagbyte >> 3) == 1) value = v;
  }
  if (!quiet) std::cout << StatusName(value) << "\n";
  return value == 1 ? 0 : 1;
}
