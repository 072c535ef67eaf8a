// demctl cancel ID.
#include "client/commands.h"

#include "client/commands/command_util.h"

namespace dem::client {
namespace {

using dem::v1::Job;

}  // namespace

int RunCancel(Context& ctx, const std::string& id) {
  grpc::ClientContext call;
  SetDeadline(ctx, call);
  dem::v1::CancelJobRequest request;
  request.set_id(id);
  Job job;
  const grpc::Status status = ctx.stub.CancelJob(&call, request, &job);
  if (!status.ok()) return FailStatus(ctx, "cancel " + id, status);
  // A running job stops within a few hundred steps, so the answer may still say running.
  ctx.out << job.id() << " "
          << (job.state() == dem::v1::JOB_STATE_CANCELLED ? "cancelled" : "cancelling") << "\n";
  ctx.out.flush();
  return kExitOk;
}

}  // namespace dem::client
