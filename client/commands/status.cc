// demctl status ID: one job, as a summary or as JSON.
#include "client/commands.h"

#include "client/commands/command_util.h"
#include "client/job_format.h"

namespace dem::client {
namespace {

using dem::v1::Job;

}  // namespace

int RunStatus(Context& ctx, const std::string& id, bool json) {
  grpc::ClientContext call;
  PrepareCall(ctx, call);
  dem::v1::GetJobRequest request;
  request.set_id(id);
  Job job;
  const grpc::Status status = ctx.stub.GetJob(&call, request, &job);
  if (!status.ok()) return FailStatus(ctx, "status " + id, status);
  ctx.out << (json ? ToJson(job) : FormatJobSummary(job));
  ctx.out.flush();
  return kExitOk;
}

}  // namespace dem::client
