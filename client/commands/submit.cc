// demctl submit: builds the spec, submits it, prints the id (and watches with --watch).
#include "client/commands.h"

#include "client/commands/command_util.h"
#include "client/units.h"

namespace dem::client {

int RunSubmit(Context& ctx, const SubmitOptions& options) {
  dem::v1::SubmitJobRequest request;
  try {
    *request.mutable_spec() = BuildSpec(options.spec);
  } catch (const UsageError& e) {
    return Fail(ctx, e.what(), kExitUsage);
  }
  request.set_new_run(options.new_run);
  grpc::ClientContext call;
  SetDeadline(ctx, call);
  dem::v1::SubmitJobResponse response;
  const grpc::Status status = ctx.stub.SubmitJob(&call, request, &response);
  if (!status.ok()) return FailStatus(ctx, "submit", status);
  ctx.out << response.job().id() << "\n";
  ctx.out.flush();
  if (!options.watch) return kExitOk;
  return RunWatch(ctx, response.job().id(), 0);
}

}  // namespace dem::client
