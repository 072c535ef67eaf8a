#include "server/dem_service.h"

#include <fstream>

namespace dem {

Status DemServiceHandler::SubmitJob(const Caller& caller, const v1::SubmitJobRequest& req,
                                    v1::SubmitJobResponse* resp) {
  const JobQueue::SubmitOptions options{req.new_run(), req.request_id(), req.sweep()};
  if (req.validate_only()) {
    StatusOr<v1::DryRun> dry = queue_->DryRun(req.spec(), caller, options);
    if (!dry.ok()) return dry.status();
    *resp->mutable_dry_run() = std::move(*dry);
    return Status::Ok();
  }
  StatusOr<v1::Job> job = queue_->Submit(req.spec(), caller, options);
  if (!job.ok()) return job.status();
  *resp->mutable_job() = std::move(*job);
  return Status::Ok();
}

Status DemServiceHandler::GetJob(const Caller& caller, const v1::GetJobRequest& req,
                                 v1::Job* resp) {
  StatusOr<v1::Job> job = queue_->Get(req.id(), caller);
  if (!job.ok()) return job.status();
  *resp = std::move(*job);
  return Status::Ok();
}

Status DemServiceHandler::ListJobs(const Caller& caller, const v1::ListJobsRequest& req,
                                   v1::ListJobsResponse* resp) {
  StatusOr<JobQueue::ListPage> page = queue_->List(req, caller);
  if (!page.ok()) return page.status();
  for (v1::Job& job : page->jobs) *resp->add_jobs() = std::move(job);
  resp->set_next_page_token(page->next_page_token);
  return Status::Ok();
}

Status DemServiceHandler::CancelJob(const Caller& caller, const v1::CancelJobRequest& req,
                                    v1::Job* resp) {
  StatusOr<v1::Job> job = queue_->Cancel(req.id(), caller);
  if (!job.ok()) return job.status();
  *resp = std::move(*job);
  return Status::Ok();
}

Status DemServiceHandler::DeleteJob(const Caller& caller, const v1::DeleteJobRequest& req,
                                    v1::DeleteJobResponse* resp) {
  StatusOr<int64_t> freed = queue_->Delete(req.id(), caller);
  if (!freed.ok()) return freed.status();
  resp->set_freed_bytes(*freed);
  return Status::Ok();
}

Status DemServiceHandler::WatchJob(const Caller& caller, const v1::WatchJobRequest& req,
                                   const std::function<bool(const v1::JobEvent&)>& write,
                                   const std::function<bool()>& stop) {
  return queue_->Watch(req.id(), caller, req.from_seq(), write, stop);
}

StatusOr<std::shared_ptr<EventLog>> DemServiceHandler::WatchLog(const Caller& caller,
                                                                const v1::WatchJobRequest& req) {
  return queue_->Events(req.id(), caller);
}

StatusOr<DemServiceHandler::FetchPlan> DemServiceHandler::PlanFetch(
    const Caller& caller, const v1::FetchResultRequest& req) {
  StatusOr<JobQueue::ResultRef> ref = queue_->Result(req.id(), caller);
  if (!ref.ok()) return ref.status();
  if (req.offset() < 0 || req.offset() > ref->size) {
    return InvalidArgument("offset = " + std::to_string(req.offset()) +
                           " is outside the allowed range [0, " + std::to_string(ref->size) + "]");
  }
  return FetchPlan{*ref, req.offset()};
}

StatusOr<v1::ResultChunk> DemServiceHandler::ReadChunk(const JobQueue::ResultRef& ref,
                                                       int64_t offset) {
  std::ifstream in(ref.path, std::ios::binary);
  if (!in) return Internal("result file " + ref.path + " is missing");
  in.seekg(offset);
  std::string buf(static_cast<size_t>(std::min<int64_t>(kChunkBytes, ref.size - offset)), '\0');
  in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
  if (in.gcount() != static_cast<std::streamsize>(buf.size()))
    return Internal("result file " + ref.path + " changed size on disk");
  v1::ResultChunk chunk;
  chunk.set_total_size(ref.size);
  chunk.set_sha256(ref.sha256);
  chunk.set_offset(offset);
  chunk.set_data(std::move(buf));
  return chunk;
}

Status DemServiceHandler::FetchResult(const Caller& caller, const v1::FetchResultRequest& req,
                                      const std::function<bool(const v1::ResultChunk&)>& write) {
  StatusOr<FetchPlan> plan = PlanFetch(caller, req);
  if (!plan.ok()) return plan.status();
  int64_t offset = plan->offset;
  do {
    StatusOr<v1::ResultChunk> chunk = ReadChunk(plan->ref, offset);
    if (!chunk.ok()) return chunk.status();
    offset += static_cast<int64_t>(chunk->data().size());
    if (!write(*chunk)) return Status::Ok();
  } while (offset < plan->ref.size);
  return Status::Ok();
}

}  // namespace dem
