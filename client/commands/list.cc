// demctl list: the jobs as a table or JSON, optionally of one state.
#include "client/commands.h"

#include <algorithm>
#include <cstdint>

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
  request.set_owner(options.owner);
  request.set_sweep(options.sweep);
  // Page by page (at most 1000 jobs each, far below the message limit) until `limit`.
  dem::v1::ListJobsResponse response;
  const size_t limit = options.limit > 0 ? static_cast<size_t>(options.limit) : SIZE_MAX;
  do {
    const size_t want = std::min<size_t>(1000, limit - response.jobs_size());
    request.set_limit(static_cast<int>(want));
    grpc::ClientContext call;
    PrepareCall(ctx, call);
    dem::v1::ListJobsResponse page;
    const grpc::Status status = ctx.stub.ListJobs(&call, request, &page);
    if (!status.ok()) return FailStatus(ctx, "list", status);
    for (auto& job : *page.mutable_jobs()) *response.add_jobs() = std::move(job);
    request.set_page_token(page.next_page_token());
  } while (!request.page_token().empty() && static_cast<size_t>(response.jobs_size()) < limit);
  if (options.json) {
    ctx.out << ToJson(response);
  } else {
    ctx.out << FormatJobTable({response.jobs().begin(), response.jobs().end()});
  }
  ctx.out.flush();
  return kExitOk;
}

}  // namespace dem::client
