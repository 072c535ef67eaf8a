// demctl list: the jobs as a table or JSON, optionally of one state.
#include "client/commands.h"

#include "client/commands/command_util.h"
#include "client/job_format.h"

namespace dem::client {

int RunList(Context& ctx, const ListOptions& options) {
  dem::v1::ListJobsRequest request;
  if (options.state) {
    const auto state = ParseStateName(*options.state);
    if (!state) {
      return Fail(ctx,
                  "--state: \"" + *options.state +
                      "\" is not a job state; expected queued, running, succeeded, failed or "
                      "cancelled",
                  kExitUsage);
    }
    request.set_state(*state);
  }
  request.set_limit(options.limit);
  grpc::ClientContext call;
  SetDeadline(ctx, call);
  dem::v1::ListJobsResponse response;
  const grpc::Status status = ctx.stub.ListJobs(&call, request, &response);
  if (!status.ok()) return FailStatus(ctx, "list", status);
  if (options.json) {
    ctx.out << ToJson(response);
  } else {
    ctx.out << FormatJobTable({response.jobs().begin(), response.jobs().end()});
  }
  ctx.out.flush();
  return kExitOk;
}

}  // namespace dem::client
