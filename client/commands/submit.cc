// demctl submit: builds the spec, submits it, prints the id (and watches with --watch).
#include "client/commands.h"

#include <openssl/rand.h>

#include <thread>

#include "client/commands/command_util.h"
#include "client/units.h"

namespace dem::client {
namespace {

std::string RandomRequestId() {
  unsigned char bytes[16];
  if (RAND_bytes(bytes, sizeof bytes) != 1) return "";
  static const char* hex = "0123456789abcdef";
  std::string id = "demctl-";
  for (unsigned char b : bytes) {
    id += hex[b >> 4];
    id += hex[b & 15];
  }
  return id;
}

}  // namespace

int RunSubmit(Context& ctx, const SubmitOptions& options) {
  dem::v1::SubmitJobRequest request;
  try {
    *request.mutable_spec() = BuildSpec(options.spec);
  } catch (const UsageError& e) {
    return Fail(ctx, e.what(), kExitUsage);
  }
  request.set_new_run(options.new_run);
  request.set_request_id(options.request_id.empty() ? RandomRequestId() : options.request_id);
  dem::v1::SubmitJobResponse response;
  grpc::Status status;
  // A reply lost to a broken connection is retried with the same request_id: the server returns
  // the job the first try created, if it did.
  for (int attempt = 1;; ++attempt) {
    grpc::ClientContext call;
    PrepareCall(ctx, call);
    status = ctx.stub.SubmitJob(&call, request, &response);
    if (status.error_code() != grpc::StatusCode::UNAVAILABLE || attempt > ctx.max_reconnects) break;
    std::this_thread::sleep_for(Backoff(ctx, attempt));
  }
  if (!status.ok()) return FailStatus(ctx, "submit", status);
  ctx.out << response.job().id() << "\n";
  ctx.out.flush();
  if (!options.watch) return kExitOk;
  return RunWatch(ctx, response.job().id(), 0);
}

}  // namespace dem::client
