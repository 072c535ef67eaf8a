// demctl cancel ID, demctl delete ID.
#include "client/commands.h"

#include "client/commands/command_util.h"

namespace dem::client {
namespace {

using dem::v1::Job;

}  // namespace

int RunCancel(Context& ctx, const std::string& id) {
  grpc::ClientContext call;
  PrepareCall(ctx, call);
  dem::v1::CancelJobRequest request;
  request.set_id(id);
  Job job;
  const grpc::Status status = ctx.stub.CancelJob(&call, request, &job);
  if (!status.ok()) return FailStatus(ctx, "cancel " + id, status);
  if (ctx.ndjson) {
    ctx.out << ToJson(job, /*one_line=*/true) << "\n";
    ctx.out.flush();
    return kExitOk;
  }
  // A running job stops within a few hundred steps, so the answer may still say running.
  ctx.out << job.id() << " "
          << (job.state() == dem::v1::JOB_STATE_CANCELLED ? "cancelled" : "cancelling") << "\n";
  ctx.out.flush();
  return kExitOk;
}

int RunDelete(Context& ctx, const std::string& id) {
  grpc::ClientContext call;
  PrepareCall(ctx, call);
  dem::v1::DeleteJobRequest request;
  request.set_id(id);
  dem::v1::DeleteJobResponse response;
  const grpc::Status status = ctx.stub.DeleteJob(&call, request, &response);
  if (!status.ok()) return FailStatus(ctx, "delete " + id, status);
  if (ctx.ndjson) {
    ctx.out << ToJson(response, /*one_line=*/true) << "\n";
  } else {
    ctx.out << id << " deleted (" << response.freed_bytes() << " bytes freed)\n";
  }
  ctx.out.flush();
  return kExitOk;
}

}  // namespace dem::client
