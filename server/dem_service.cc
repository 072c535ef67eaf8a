#include "server/dem_service.h"

#include <fstream>

namespace dem {

Status DemServiceHandler::SubmitJob(const v1::SubmitJobRequest& req, v1::SubmitJobResponse* resp) {
  StatusOr<v1::Job> job = queue_->Submit(req.spec(), req.new_run());
  if (!job.ok()) return job.status();
  *resp->mutable_job() = std::move(*job);
  return Status::Ok();
}

Status DemServiceHandler::GetJob(const v1::GetJobRequest& req, v1::Job* resp) {
  StatusOr<v1::Job> job = queue_->Get(req.id());
  if (!job.ok()) return job.status();
  *resp = std::move(*job);
  return Status::Ok();
}

Status DemServiceHandler::ListJobs(const v1::ListJobsRequest& req, v1::ListJobsResponse* resp) {
  if (req.limit() < 0 || req.limit() > 10000) {
    return InvalidArgument("limit = " + std::to_string(req.limit()) +
                           " is outside the allowed range [0, 10000]");
  }
  for (v1::Job& job : queue_->List(req.state(), req.limit())) *resp->add_jobs() = std::move(job);
  return Status::Ok();
}

Status DemServiceHandler::CancelJob(const v1::CancelJobRequest& req, v1::Job* resp) {
  StatusOr<v1::Job> job = queue_->Cancel(req.id());
  if (!job.ok()) return job.status();
  *resp = std::move(*job);
  return Status::Ok();
}

Status DemServiceHandler::WatchJob(const v1::WatchJobRequest& req,
                                   const std::function<bool(const v1::JobEvent&)>& write,
                                   const std::function<bool()>& stop) {
  return queue_->Watch(req.id(), req.from_seq(), write, stop);
}

Status DemServiceHandler::FetchResult(const v1::FetchResultRequest& req,
                                      const std::function<bool(const v1::ResultChunk&)>& write) {
  StatusOr<JobQueue::ResultRef> ref = queue_->Result(req.id());
  if (!ref.ok()) return ref.status();
  if (req.offset() < 0 || req.offset() > ref->size) {
    return InvalidArgument("offset = " + std::to_string(req.offset()) +
                           " is outside the allowed range [0, " + std::to_string(ref->size) + "]");
  }
  std::ifstream in(ref->path, std::ios::binary);
  if (!in) return Internal("result file of job " + req.id() + " is missing from the data dir");
  in.seekg(req.offset());
  int64_t offset = req.offset();
  std::string buf(kChunkBytes, '\0');
  do {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize got = in.gcount();
    v1::ResultChunk chunk;
    chunk.set_total_size(ref->size);
    chunk.set_sha256(ref->sha256);
    chunk.set_offset(offset);
    chunk.set_data(buf.data(), static_cast<size_t>(got));
    offset += got;
    if (!write(chunk)) return Status::Ok();
  } while (in && offset < ref->size);
  if (offset != ref->size)
    return Internal("result file of job " + req.id() + " changed size on disk");
  return Status::Ok();
}

grpc::Status ToGrpcStatus(const Status& s) {
  grpc::StatusCode code = grpc::StatusCode::UNKNOWN;
  switch (s.code()) {
    case StatusCode::kOk: return grpc::Status::OK;
    case StatusCode::kInvalidArgument: code = grpc::StatusCode::INVALID_ARGUMENT; break;
    case StatusCode::kResourceExhausted: code = grpc::StatusCode::RESOURCE_EXHAUSTED; break;
    case StatusCode::kNotFound: code = grpc::StatusCode::NOT_FOUND; break;
    case StatusCode::kFailedPrecondition: code = grpc::StatusCode::FAILED_PRECONDITION; break;
    case StatusCode::kCancelled: code = grpc::StatusCode::CANCELLED; break;
    case StatusCode::kAborted: code = grpc::StatusCode::ABORTED; break;
    case StatusCode::kUnavailable: code = grpc::StatusCode::UNAVAILABLE; break;
    case StatusCode::kInternal: code = grpc::StatusCode::INTERNAL; break;
  }
  return {code, s.message()};
}

grpc::Status GrpcDemService::SubmitJob(grpc::ServerContext*, const v1::SubmitJobRequest* req,
                                       v1::SubmitJobResponse* resp) {
  return ToGrpcStatus(handler_->SubmitJob(*req, resp));
}
grpc::Status GrpcDemService::GetJob(grpc::ServerContext*, const v1::GetJobRequest* req,
                                    v1::Job* resp) {
  return ToGrpcStatus(handler_->GetJob(*req, resp));
}
grpc::Status GrpcDemService::ListJobs(grpc::ServerContext*, const v1::ListJobsRequest* req,
                                      v1::ListJobsResponse* resp) {
  return ToGrpcStatus(handler_->ListJobs(*req, resp));
}
grpc::Status GrpcDemService::CancelJob(grpc::ServerContext*, const v1::CancelJobRequest* req,
                                       v1::Job* resp) {
  return ToGrpcStatus(handler_->CancelJob(*req, resp));
}
grpc::Status GrpcDemService::WatchJob(grpc::ServerContext* ctx, const v1::WatchJobRequest* req,
                                      grpc::ServerWriter<v1::JobEvent>* writer) {
  return ToGrpcStatus(handler_->WatchJob(
      *req, [writer](const v1::JobEvent& ev) { return writer->Write(ev); },
      [ctx] { return ctx->IsCancelled(); }));
}
grpc::Status GrpcDemService::FetchResult(grpc::ServerContext*, const v1::FetchResultRequest* req,
                                         grpc::ServerWriter<v1::ResultChunk>* writer) {
  return ToGrpcStatus(
      handler_->FetchResult(*req, [writer](const v1::ResultChunk& c) { return writer->Write(c); }));
}

}  // namespace dem
