// The service in two layers, as in gRPC's route_guide: DemServiceHandler implements every rpc on
// plain protobuf messages, a Caller and callbacks (testable without a network), and the transport
// in server/grpc_service.h maps gRPC's callback API, credentials and status codes onto it.
#pragma once

#include <functional>
#include <optional>
#include <string>

#include "common/status.h"
#include "dem/v1/dem.pb.h"
#include "server/auth.h"
#include "server/job_queue.h"

namespace dem {

class DemServiceHandler {
 public:
  explicit DemServiceHandler(JobQueue* queue) : queue_(queue) {}

  Status SubmitJob(const Caller& caller, const v1::SubmitJobRequest& req,
                   v1::SubmitJobResponse* resp);
  Status GetJob(const Caller& caller, const v1::GetJobRequest& req, v1::Job* resp);
  Status ListJobs(const Caller& caller, const v1::ListJobsRequest& req, v1::ListJobsResponse* resp);
  Status CancelJob(const Caller& caller, const v1::CancelJobRequest& req, v1::Job* resp);
  Status DeleteJob(const Caller& caller, const v1::DeleteJobRequest& req,
                   v1::DeleteJobResponse* resp);
  // Blocking form for in-process use: `write` returns false when the client has gone; `stop` is
  // polled between events. The gRPC transport streams from WatchLog() without a thread per call.
  Status WatchJob(const Caller& caller, const v1::WatchJobRequest& req,
                  const std::function<bool(const v1::JobEvent&)>& write,
                  const std::function<bool()>& stop);
  StatusOr<std::shared_ptr<EventLog>> WatchLog(const Caller& caller,
                                               const v1::WatchJobRequest& req);

  // What a fetch streams, chunk by chunk, and from where: the result file at ref.path, or, with
  // xdmf_for, `view`, its XDMF view naming the client's file (ref: the .xmf, the view's size and
  // SHA-256).
  struct FetchPlan {
    JobQueue::ResultRef ref;
    int64_t offset = 0;
    std::optional<std::string> view;
  };
  StatusOr<FetchPlan> PlanFetch(const Caller& caller, const v1::FetchResultRequest& req);
  // Reads the chunk at `offset` (at most kChunkBytes); an empty chunk data at the end.
  static StatusOr<v1::ResultChunk> ReadChunk(const FetchPlan& plan, int64_t offset);
  Status FetchResult(const Caller& caller, const v1::FetchResultRequest& req,
                     const std::function<bool(const v1::ResultChunk&)>& write);

  static constexpr size_t kChunkBytes = 1 << 20;

 private:
  JobQueue* queue_;
};

}  // namespace dem
