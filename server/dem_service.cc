#include "server/dem_service.h"

#include <algorithm>
#include <fstream>
#include <string>

#include "common/sha256.h"
#include "server/spec_validation.h"
#include "server/xdmf.h"

namespace dem {
namespace {

// xdmf_for: a base name that the client stores the HDF5 file under, next to the view.
Status CheckXdmfFor(const std::string& name) {
  if (name.empty()) return Status::Ok();  // the HDF5 file itself
  std::string why;
  if (name.size() > 255) {
    why = "is " + std::to_string(name.size()) + " bytes long";
  } else if (name == "." || name == "..") {
    why = "is \"" + name + "\"";
  } else if (name.find('/') != std::string::npos) {
    why = "contains '/'";
  } else if (name.find(':') != std::string::npos) {
    why = "contains ':'";
  } else {
    for (size_t i = 0; i < name.size() && why.empty(); ++i) {
      const auto c = static_cast<unsigned char>(name[i]);
      const bool c1 = c == 0xC2 && i + 1 < name.size() &&  // U+0080 to U+009F in UTF-8
                      static_cast<unsigned char>(name[i + 1]) >= 0x80 &&
                      static_cast<unsigned char>(name[i + 1]) <= 0x9F;
      if (c < 0x20 || c == 0x7F || c1) why = "contains a control character";
    }
  }
  if (why.empty()) return Status::Ok();
  return InvalidArgument("xdmf_for " + why +
                         ": it must be a base name, 1 to 255 bytes of printable characters "
                         "without '/' or ':', neither \".\" nor \"..\"");
}

}  // namespace

Status DemServiceHandler::SubmitJob(const Caller& caller, const v1::SubmitJobRequest& req,
                                    v1::SubmitJobResponse* resp) {
  JobQueue::SubmitOptions options{req.new_run(), req.request_id(), req.sweep()};
  if (req.validate_only()) {
    std::vector<FieldViolation> bad;
    if (req.batch_jobs_before() < 0)
      bad.push_back(
          {"batch_jobs_before",
           "batch_jobs_before = " + std::to_string(req.batch_jobs_before()) + " must be >= 0"});
    if (req.batch_particle_steps_before() < 0)
      bad.push_back({"batch_particle_steps_before",
                     "batch_particle_steps_before = " +
                         std::to_string(req.batch_particle_steps_before()) + " must be >= 0"});
    if (!bad.empty()) return InvalidSpec(std::move(bad));
    options.batch_jobs_before = req.batch_jobs_before();
    options.batch_particle_steps_before = req.batch_particle_steps_before();
    StatusOr<v1::DryRun> dry = queue_->DryRun(req.spec(), caller, options);
    if (!dry.ok()) return dry.status();
    *resp->mutable_dry_run() = std::move(*dry);
    return Status::Ok();
  }
  StatusOr<JobQueue::Submitted> submitted = queue_->SubmitOrReplay(req.spec(), caller, options);
  if (!submitted.ok()) return submitted.status();
  *resp->mutable_job() = std::move(submitted->job);
  resp->set_replayed(submitted->replayed);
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
  if (Status s = CheckXdmfFor(req.xdmf_for()); !s.ok()) return s;
  StatusOr<JobQueue::ResultRef> ref = queue_->Result(req.id(), caller);
  if (!ref.ok()) return ref.status();
  FetchPlan plan{*ref, req.offset(), std::nullopt};
  if (!req.xdmf_for().empty()) {
    // Made anew for each fetch: a few kilobytes, and the name is the client's.
    const std::string xmf = XdmfPathFor(ref->path);
    StatusOr<std::string> view = ReadXdmfFile(xmf);
    if (view.status().code() == StatusCode::kNotFound) {
      return NotFound("job " + req.id() +
                      " has no XDMF view: it stored neither mean fields nor final particles");
    }
    if (!view.ok()) return view.status();
    plan.view = WithHdf5FileName(*view, req.xdmf_for());
    plan.ref =
        JobQueue::ResultRef{xmf, static_cast<int64_t>(plan.view->size()), Sha256::Hex(*plan.view)};
  }
  if (req.offset() < 0 || req.offset() > plan.ref.size) {
    return InvalidArgument("offset = " + std::to_string(req.offset()) +
                           " is outside the allowed range [0, " + std::to_string(plan.ref.size) +
                           "]");
  }
  return plan;
}

StatusOr<v1::ResultChunk> DemServiceHandler::ReadChunk(const FetchPlan& plan, int64_t offset) {
  const JobQueue::ResultRef& ref = plan.ref;
  const size_t size = static_cast<size_t>(std::min<int64_t>(kChunkBytes, ref.size - offset));
  std::string buf;
  if (plan.view) {
    buf = plan.view->substr(static_cast<size_t>(offset), size);
  } else {
    std::ifstream in(ref.path, std::ios::binary);
    if (!in) return Internal("result file " + ref.path + " is missing");
    in.seekg(offset);
    buf.assign(size, '\0');
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    if (in.gcount() != static_cast<std::streamsize>(buf.size()))
      return Internal("result file " + ref.path + " changed size on disk");
  }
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
    StatusOr<v1::ResultChunk> chunk = ReadChunk(*plan, offset);
    if (!chunk.ok()) return chunk.status();
    offset += static_cast<int64_t>(chunk->data().size());
    if (!write(*chunk)) return Status::Ok();
  } while (offset < plan->ref.size);
  return Status::Ok();
}

}  // namespace dem
