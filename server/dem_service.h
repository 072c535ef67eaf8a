// The service in two layers, as in gRPC's route_guide: DemServiceHandler implements every rpc on
// plain protobuf messages and callbacks (testable without a network), and GrpcDemService is the
// thin transport adapter that maps grpc::ServerContext / ServerWriter and status codes onto it.
#pragma once

#include <functional>

#include <grpcpp/grpcpp.h>

#include "common/status.h"
#include "dem/v1/dem.grpc.pb.h"
#include "server/job_queue.h"

namespace dem {

class DemServiceHandler {
 public:
  explicit DemServiceHandler(JobQueue* queue) : queue_(queue) {}

  Status SubmitJob(const v1::SubmitJobRequest& req, v1::SubmitJobResponse* resp);
  Status GetJob(const v1::GetJobRequest& req, v1::Job* resp);
  Status ListJobs(const v1::ListJobsRequest& req, v1::ListJobsResponse* resp);
  Status CancelJob(const v1::CancelJobRequest& req, v1::Job* resp);
  // `write` returns false when the client has gone; `stop` is polled between events.
  Status WatchJob(const v1::WatchJobRequest& req,
                  const std::function<bool(const v1::JobEvent&)>& write,
                  const std::function<bool()>& stop);
  Status FetchResult(const v1::FetchResultRequest& req,
                     const std::function<bool(const v1::ResultChunk&)>& write);

  static constexpr size_t kChunkBytes = 1 << 20;

 private:
  JobQueue* queue_;
};

grpc::Status ToGrpcStatus(const Status& status);

class GrpcDemService final : public v1::DemService::Service {
 public:
  explicit GrpcDemService(DemServiceHandler* handler) : handler_(handler) {}

  grpc::Status SubmitJob(grpc::ServerContext*, const v1::SubmitJobRequest*,
                         v1::SubmitJobResponse*) override;
  grpc::Status GetJob(grpc::ServerContext*, const v1::GetJobRequest*, v1::Job*) override;
  grpc::Status ListJobs(grpc::ServerContext*, const v1::ListJobsRequest*,
                        v1::ListJobsResponse*) override;
  grpc::Status CancelJob(grpc::ServerContext*, const v1::CancelJobRequest*, v1::Job*) override;
  grpc::Status WatchJob(grpc::ServerContext*, const v1::WatchJobRequest*,
                        grpc::ServerWriter<v1::JobEvent>*) override;
  grpc::Status FetchResult(grpc::ServerContext*, const v1::FetchResultRequest*,
                           grpc::ServerWriter<v1::ResultChunk>*) override;

 private:
  DemServiceHandler* handler_;
};

}  // namespace dem
