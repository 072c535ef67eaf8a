#include "server/job_queue.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>

#include <spdlog/spdlog.h>

#include "common/sha256.h"
#include "core/run/memory_estimate.h"
#include "core/run/run_simulation.h"
#include "server/failpoint.h"
#include "server/job_checkpointer.h"
#include "server/job_queue_entry.h"
#include "server/job_runner.h"
#include "server/provenance.h"
#include "server/run_events.h"
#include "server/xdmf.h"

namespace dem {

bool IsTerminal(v1::JobState s) {
  return s == v1::JOB_STATE_SUCCEEDED || s == v1::JOB_STATE_FAILED || s == v1::JOB_STATE_CANCELLED;
}

double UnixNow() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

const Caller& LocalAdmin() {
  static const Caller caller{kLocalUser, true};
  return caller;
}

namespace {

Status NoSuchJob(const std::string& id) { return NotFound("no job with id '" + id + "'"); }

// Batch jobs run in other directories and on other hosts: they get full paths. Without a working
// directory, the path stays as given.
std::string AbsolutePath(const std::string& path) {
  std::error_code ec;
  const std::filesystem::path abs = std::filesystem::absolute(path, ec);
  return ec ? path : abs.string();
}

}  // namespace

// Bridges the engine's callbacks (on the worker thread) to the job's event log.
class JobQueue::Observer : public RunObserver {
 public:
  Observer(JobQueue* queue, Entry* entry, JobCheckpointer* checkpointer)
      : queue_(queue), entry_(entry), checkpointer_(checkpointer) {}

  void OnProgress(const RunProgress& p) override {
    v1::JobEvent ev;
    v1::Progress* out = ev.mutable_progress();
    *out = ProgressToProto(p);
    v1::Job snapshot;
    {
      std::lock_guard<std::mutex> lock(queue_->mu_);
      *entry_->job.mutable_progress() = *out;
      queue_->PushEvent(*entry_, std::move(ev));
      snapshot = entry_->job;
    }
    // About once a second, and outside mu_ so that gRPC threads never wait on SQLite: it keeps the
    // event numbering durable. Only this worker writes a running job, so snapshots stay in order.
    (void)queue_->store_->Update(snapshot);
  }

  void OnFrame(const FieldFrame& f) override {
    v1::JobEvent ev;
    *ev.mutable_frame() = FrameToProto(f);
    std::lock_guard<std::mutex> lock(queue_->mu_);
    queue_->PushEvent(*entry_, std::move(ev));
  }

  // Cancellation stops without saving; a shutdown drains (below).
  bool StopRequested() override { return entry_->cancel_requested.load(std::memory_order_relaxed); }

  bool CheckpointDue() override { return checkpointer_->Due(); }
  // A shutdown saves the job at the step it reached, so that the next server resumes it there.
  bool DrainRequested() override {
    return queue_->interrupt_.load(std::memory_order_relaxed) &&
           !entry_->cancel_requested.load(std::memory_order_relaxed);
  }

  void OnCheckpoint(RunState& state) override {
    checkpointer_->Save(state);
    std::lock_guard<std::mutex> lock(queue_->mu_);
    entry_->job.set_checkpoint_step(checkpointer_->last_step());
    entry_->job.set_checkpoint_time_s(checkpointer_->last_time_s());
  }

 private:
  JobQueue* queue_;
  Entry* entry_;
  JobCheckpointer* checkpointer_;
};

StatusOr<std::unique_ptr<JobQueue>> JobQueue::Open(JobQueueOptions options) {
  std::error_code ec;
  for (const char* dir : {"results", "checkpoints"}) {
    std::filesystem::create_directories(std::filesystem::path(options.data_dir) / dir, ec);
    if (ec) return Internal("cannot create data dir " + options.data_dir + ": " + ec.message());
  }
  auto store = JobStore::Open((std::filesystem::path(options.data_dir) / "jobs.db").string());
  if (!store.ok()) return store.status();
  std::unique_ptr<JobQueue> q(new JobQueue(std::move(options), std::move(*store)));
  q->RemoveLeftovers();
  if (Status s = q->store_->ReserveIdsThrough(q->LargestIdOnDisk()); !s.ok()) return s;

  auto jobs = q->store_->LoadAll();
  if (!jobs.ok()) return jobs.status();
  int requeued = 0;
  for (v1::Job& job : *jobs) {
    auto entry = std::make_shared<Entry>();
    auto config = SpecToConfig(job.spec(), q->options_.limits);
    if (!config.ok() && !IsTerminal(job.state())) {
      // The limits of this server may be tighter than those of the one that accepted the job.
      job.set_state(v1::JOB_STATE_FAILED);
      job.set_message("refused after restart: " + config.status().message());
      job.set_finished_unix_s(UnixNow());
      (void)q->store_->Update(job);
    } else if (config.ok()) {
      entry->config = *config;
    }
    // A job in Slurm kept running while no demd was up: follow it again, from its events file's
    // current end (watchers resume from the stored event numbering).
    const bool in_slurm = !IsTerminal(job.state()) && !job.batch_job_id().empty();
    if (in_slurm && q->options_.backend == JobQueueOptions::Backend::kSlurm) {
      std::error_code size_ec;
      const auto size =
          std::filesystem::file_size(FilesOf(q->data_dir_abs_, job.id()).events, size_ec);
      entry->events_offset = size_ec ? 0 : static_cast<int64_t>(size);
    } else if (in_slurm) {
      spdlog::warn("job {} was handed to Slurm as job {}: run here instead; scancel that one",
                   job.id(), job.batch_job_id());
      job.clear_batch_job_id();
      if (job.state() == v1::JOB_STATE_RUNNING) q->RecoverCrashed(job);
    } else if (job.state() == v1::JOB_STATE_RUNNING) {
      q->RecoverCrashed(job);
    }
    if (job.state() == v1::JOB_STATE_QUEUED && job.batch_job_id().empty()) {
      job.clear_progress();  // the last attempt's; the next one reports its own
      q->pending_.push_back(JobNumber(job.id()));
      ++requeued;
      (void)q->store_->Update(job);
    }
    entry->log = std::make_shared<EventLog>(q->options_.events, job.last_event_seq() + 1,
                                            q->notifier_.get());
    entry->job = std::move(job);
    v1::JobEvent ev;
    ev.set_state(entry->job.state());
    ev.set_message(entry->job.message());
    q->PushEvent(*entry, std::move(ev));
    q->jobs_[JobNumber(entry->job.id())] = std::move(entry);
  }
  spdlog::info("job store {}: {} jobs, {} requeued", q->options_.data_dir, q->jobs_.size(),
               requeued);
  return q;
}

void JobQueue::RecoverCrashed(v1::Job& job) {
  // A clean shutdown stores its interrupted jobs as QUEUED: RUNNING here means the server died.
  job.set_crashes(job.crashes() + 1);
  const int64_t step = std::max(job.checkpoint_step(), job.progress().step());
  if (options_.max_crashes > 0 && job.crashes() >= options_.max_crashes) {
    job.set_state(v1::JOB_STATE_FAILED);
    job.set_message("not run again: the server stopped abnormally during " +
                    std::to_string(job.crashes()) + " of its runs (the last at step " +
                    std::to_string(step) +
                    "); see the server log of that time (demd --max-crashes)");
    job.set_finished_unix_s(UnixNow());
    spdlog::error("job {}: {}", job.id(), job.message());
    (void)store_->Update(job);
    return;
  }
  spdlog::warn(
      "job {}: the server stopped abnormally while it ran (crash {} of at most {}); "
      "running it again",
      job.id(), job.crashes(), options_.max_crashes);
  job.set_state(v1::JOB_STATE_QUEUED);
}

JobQueue::JobQueue(JobQueueOptions options, std::unique_ptr<JobStore> store)
    : options_(std::move(options)),
      data_dir_abs_(AbsolutePath(options_.data_dir)),
      store_(std::move(store)),
      notifier_(std::make_unique<Notifier>()) {}

JobQueue::~JobQueue() { Shutdown(); }

void JobQueue::Start() {
  std::lock_guard<std::mutex> lock(mu_);
  if (!workers_.empty() || slurm_thread_.joinable() || shutting_down_) return;
  if (options_.retain_days > 0) janitor_ = std::thread([this] { JanitorLoop(); });
  if (options_.backend == JobQueueOptions::Backend::kSlurm) {
    slurm_thread_ = std::thread([this] { SlurmLoop(); });
    spdlog::info("Slurm backend: jobs run as sbatch of {}, {} threads per job by default",
                 options_.slurm.demd_path, options_.limits.hardware_threads);
    return;
  }
  for (int i = 0; i < options_.workers; ++i) workers_.emplace_back([this] { WorkerLoop(); });
  spdlog::info("{} workers, {} threads per job", options_.workers,
               options_.limits.hardware_threads);
}

void JobQueue::Shutdown() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (shutting_down_) return;
    shutting_down_ = true;
    interrupt_ = true;
  }
  Failpoint("drain");  // submissions refused, running jobs told to save
  work_cv_.notify_all();
  janitor_cv_.notify_all();
  for (std::thread& t : workers_) t.join();
  workers_.clear();
  if (janitor_.joinable()) janitor_.join();
  if (slurm_thread_.joinable()) slurm_thread_.join();  // jobs in Slurm go on; the next demd follows
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& [n, e] : jobs_) e->log->Close();  // watchers: UNAVAILABLE, resume elsewhere
}

void JobQueue::JanitorLoop() {
  // Often enough that nothing outlives its retention by more than a tenth of it (at most 10 min).
  const double period_s = std::clamp(options_.retain_days * 86400.0 / 10.0, 0.05, 600.0);
  std::unique_lock<std::mutex> lock(mu_);
  while (!shutting_down_) {
    lock.unlock();
    ApplyRetention();
    lock.lock();
    janitor_cv_.wait_for(lock, std::chrono::duration<double>(period_s),
                         [&] { return shutting_down_; });
  }
}

void JobQueue::ApplyRetention() {
  if (options_.retain_days <= 0) return;
  const double cutoff = UnixNow() - options_.retain_days * 86400.0;
  std::vector<std::string> old;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& [n, e] : jobs_) {
      if (IsTerminal(e->job.state()) && e->job.finished_unix_s() < cutoff)
        old.push_back(e->job.id());
    }
  }
  for (const std::string& id : old) {
    StatusOr<int64_t> freed = Delete(id, LocalAdmin());
    if (freed.ok())
      spdlog::info("job {} deleted after {} days (--retain-days)", id, options_.retain_days);
  }
}

std::string JobQueue::Scrub(std::string message) const {
  std::error_code ec;
  const std::string dir = std::filesystem::absolute(options_.data_dir, ec).string();
  for (const std::string& d : {dir + "/", options_.data_dir + "/"}) {
    if (d.size() < 2) continue;
    for (size_t at; (at = message.find(d)) != std::string::npos;)
      message.replace(at, d.size(), "DATA_DIR");
  }
  return message;
}

std::string JobQueue::ResultPath(const std::string& id) const {
  return (std::filesystem::path(options_.data_dir) / "results" / (id + ".h5")).string();
}

int64_t JobQueue::LargestIdOnDisk() const {
  namespace fs = std::filesystem;
  int64_t largest = 0;
  for (const char* dir : {"results", "checkpoints", "beds"}) {
    std::error_code ec;
    for (const fs::directory_entry& e :
         fs::directory_iterator(fs::path(options_.data_dir) / dir, ec)) {
      const std::string name = e.path().filename().string();
      if (name.rfind("j-", 0) != 0) continue;
      largest = std::max<int64_t>(largest, std::atoll(name.c_str() + 2));
    }
  }
  return largest;
}

void JobQueue::RemoveLeftovers() const {
  namespace fs = std::filesystem;
  for (const char* dir : {"results", "checkpoints"}) {
    std::error_code ec;
    for (const fs::directory_entry& e :
         fs::directory_iterator(fs::path(options_.data_dir) / dir, ec)) {
      const std::string ext = e.path().extension().string();
      if (ext != ".partial" && ext != ".tmp") continue;
      std::error_code rm;
      fs::remove(e.path(), rm);
      spdlog::info("removed {} (left by an interrupted write)", e.path().string());
    }
  }
}

std::string JobQueue::CheckpointPath(const std::string& id) const {
  return (std::filesystem::path(options_.data_dir) / "checkpoints" / (id + ".h5")).string();
}

void JobQueue::PushEvent(Entry& entry, v1::JobEvent event) {
  entry.job.set_last_event_seq(entry.log->Push(std::move(event)));
}

void JobQueue::SetState(Entry& entry, v1::JobState state, const std::string& raw_message) {
  const std::string message = Scrub(raw_message);
  entry.job.set_state(state);
  entry.job.set_message(message);
  if (state == v1::JOB_STATE_RUNNING) entry.job.set_started_unix_s(UnixNow());
  if (IsTerminal(state)) entry.job.set_finished_unix_s(UnixNow());
  v1::JobEvent ev;
  ev.set_state(state);
  ev.set_message(message);
  PushEvent(entry, std::move(ev));
  Status s = store_->Update(entry.job);
  if (!s.ok()) spdlog::error("job {}: {}", entry.job.id(), s.message());
}

const JobQueue::Entry* JobQueue::FindFinishedTwin(const std::string& spec_sha256) const {
  for (const auto& [n, e] : jobs_) {
    const v1::Job& j = e->job;
    std::error_code ec;
    if (!e->deleting && j.state() == v1::JOB_STATE_SUCCEEDED && j.spec_sha256() == spec_sha256 &&
        j.engine_build() == EngineBuildId() && std::filesystem::exists(ResultPath(j.id()), ec))
      return e.get();
  }
  return nullptr;
}

bool JobQueue::TakeCachedResult(Entry& entry, const Entry& twin) {
  namespace fs = std::filesystem;
  const std::string id = entry.job.id(), from = twin.job.id();
  std::error_code ec;
  // A link, never a copy: this runs on a gRPC thread under mu_.
  fs::create_hard_link(ResultPath(from), ResultPath(id), ec);
  if (ec) {
    spdlog::warn("job {}: cannot reuse the result of {} ({}); running it", id, from, ec.message());
    return false;
  }
  // The view names its .h5 by file name: this job's own, a few kilobytes written anew.
  if (StatusOr<std::string> view = ReadXdmfFile(XdmfPathFor(ResultPath(from))); view.ok()) {
    const std::string name = fs::path(ResultPath(id)).filename().string();
    if (Status s = WriteXdmfFile(XdmfPathFor(ResultPath(id)), WithHdf5FileName(*view, name));
        !s.ok()) {
      spdlog::warn("job {}: cannot reuse the result of {} ({}); running it", id, from, s.message());
      return false;
    }
  }
  v1::Job& job = entry.job;
  job.set_cached_from(from);
  job.set_engine_build(twin.job.engine_build());
  job.set_result_size_bytes(twin.job.result_size_bytes());
  job.set_result_sha256(twin.job.result_sha256());
  job.set_particle_count(twin.job.particle_count());
  job.set_wall_particle_count(twin.job.wall_particle_count());
  *job.mutable_progress() = twin.job.progress();
  SetState(entry, v1::JOB_STATE_SUCCEEDED, "");
  spdlog::info("job {}: the result of the identical job {} returned (cached)", id, from);
  return true;
}

StatusOr<std::shared_ptr<JobQueue::Entry>> JobQueue::Find(const std::string& id,
                                                          const Caller& caller) const {
  auto it = jobs_.find(JobNumber(id));
  // Same answer for a job that does not exist and one the caller may not see.
  if (it == jobs_.end() || !caller.Sees(it->second->job.owner())) return NoSuchJob(id);
  return it->second;
}

StatusOr<v1::Job> JobQueue::Get(const std::string& id) const { return Get(id, LocalAdmin()); }

StatusOr<v1::Job> JobQueue::Get(const std::string& id, const Caller& caller) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto e = Find(id, caller);
  if (!e.ok()) return e.status();
  return (*e)->job;
}

std::vector<v1::Job> JobQueue::List(v1::JobState state, int limit) const {
  v1::ListJobsRequest req;
  req.set_state(state);
  req.set_limit(limit);
  auto page = List(req, LocalAdmin());
  return page.ok() ? std::move(page->jobs) : std::vector<v1::Job>{};
}

StatusOr<JobQueue::ListPage> JobQueue::List(const v1::ListJobsRequest& req,
                                            const Caller& caller) const {
  if (req.limit() < 0 || req.limit() > 1000) {
    return InvalidArgument("limit = " + std::to_string(req.limit()) +
                           " is outside the allowed range [0, 1000]");
  }
  if (!caller.admin && !req.owner().empty() && req.owner() != caller.user)
    return InvalidArgument("owner = '" + req.owner() + "': users list only their own jobs");
  // The token is the number of the last job of the previous page: later submissions, with larger
  // numbers, never shift the pages after it.
  int64_t before = std::numeric_limits<int64_t>::max();
  if (!req.page_token().empty()) {
    before = JobNumber(req.page_token());
    if (before < 0) return InvalidArgument("page_token is not one this server handed out");
  }
  const size_t limit = req.limit() == 0 ? 100 : static_cast<size_t>(req.limit());
  const std::string& owner = caller.admin ? req.owner() : caller.user;
  ListPage page;
  std::lock_guard<std::mutex> lock(mu_);
  for (auto it = std::make_reverse_iterator(jobs_.lower_bound(before)); it != jobs_.rend(); ++it) {
    const v1::Job& job = it->second->job;
    if (!owner.empty() && job.owner() != owner) continue;
    if (req.state() != v1::JOB_STATE_UNSPECIFIED && job.state() != req.state()) continue;
    if (!req.sweep().empty() && job.sweep() != req.sweep()) continue;
    if (page.jobs.size() == limit) {
      page.next_page_token = page.jobs.back().id();
      break;
    }
    page.jobs.push_back(job);
  }
  return page;
}

StatusOr<v1::Job> JobQueue::Cancel(const std::string& id) { return Cancel(id, LocalAdmin()); }

StatusOr<v1::Job> JobQueue::Cancel(const std::string& id, const Caller& caller) {
  std::lock_guard<std::mutex> lock(mu_);
  auto found = Find(id, caller);
  if (!found.ok()) return found.status();
  Entry& e = **found;
  if (IsTerminal(e.job.state())) {
    return FailedPrecondition("job " + id + " has already ended (" +
                              v1::JobState_Name(e.job.state()) + ")");
  }
  e.cancel_requested = true;
  // A job already in Slurm ends when scancel has acted (job_queue_slurm.cc).
  if (e.job.state() == v1::JOB_STATE_QUEUED && e.job.batch_job_id().empty()) {
    const int64_t n = JobNumber(id);
    pending_.erase(std::remove(pending_.begin(), pending_.end(), n), pending_.end());
    SetState(e, v1::JOB_STATE_CANCELLED, "cancelled while queued");
  }
  // A running job sees cancel_requested at its next guard check; its worker records CANCELLED.
  spdlog::info("job {} cancel requested by {}", id, caller.user);
  return e.job;
}

StatusOr<int64_t> JobQueue::Delete(const std::string& id, const Caller& caller) {
  std::shared_ptr<Entry> entry;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto found = Find(id, caller);
    if (!found.ok()) return found.status();
    entry = *found;
    if (entry->deleting) return NoSuchJob(id);
    if (!IsTerminal(entry->job.state())) {
      return FailedPrecondition("job " + id + " is " + v1::JobState_Name(entry->job.state()) +
                                ": cancel it before deleting it");
    }
    if (Status s = store_->Delete(id); !s.ok()) return s;
    entry->deleting = true;
  }
  entry->log->Close();
  int64_t freed = 0;
  for (const std::string& path :
       {ResultPath(id), XdmfPathFor(ResultPath(id)), CheckpointPath(id)}) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    if (!ec && std::filesystem::remove(path, ec)) freed += static_cast<int64_t>(size);
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    jobs_.erase(JobNumber(id));
  }
  spdlog::info("job {} deleted by {} ({} bytes freed)", id, caller.user, freed);
  return freed;
}

StatusOr<std::shared_ptr<EventLog>> JobQueue::Events(const std::string& id,
                                                     const Caller& caller) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto e = Find(id, caller);
  if (!e.ok()) return e.status();
  return (*e)->log;
}

Status JobQueue::Watch(const std::string& id, uint64_t from_seq,
                       const std::function<bool(const v1::JobEvent&)>& write,
                       const std::function<bool()>& stop) const {
  return Watch(id, LocalAdmin(), from_seq, write, stop);
}

Status JobQueue::Watch(const std::string& id, const Caller& caller, uint64_t from_seq,
                       const std::function<bool(const v1::JobEvent&)>& write,
                       const std::function<bool()>& stop) const {
  StatusOr<std::shared_ptr<EventLog>> found = Events(id, caller);
  if (!found.ok()) return found.status();
  const EventLog& log = **found;
  uint64_t next = std::max<uint64_t>(from_seq, 1);
  while (true) {
    log.WaitFor(next, std::chrono::milliseconds(250));
    const std::vector<EventLog::Event> batch = log.Read(next, 64);
    if (batch.empty() && log.closed()) {
      return Status(StatusCode::kUnavailable,
                    "server is shutting down; resume with from_seq = " + std::to_string(next));
    }
    for (const EventLog::Event& ev : batch) {
      if (!write(*ev)) return Status::Ok();
      next = ev->seq() + 1;
    }
    if (log.ended() && next >= log.next_seq()) return Status::Ok();
    if (stop()) return Status::Ok();
  }
}

StatusOr<JobQueue::ResultRef> JobQueue::Result(const std::string& id) const {
  return Result(id, LocalAdmin());
}

StatusOr<JobQueue::ResultRef> JobQueue::Result(const std::string& id, const Caller& caller) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto e = Find(id, caller);
  if (!e.ok()) return e.status();
  const v1::Job& job = (*e)->job;
  if (job.state() != v1::JOB_STATE_SUCCEEDED) {
    return Status(StatusCode::kFailedPrecondition,
                  "job " + id + " has no result: it is " + v1::JobState_Name(job.state()));
  }
  return ResultRef{ResultPath(id), job.result_size_bytes(), job.result_sha256()};
}

std::shared_ptr<JobQueue::Entry> JobQueue::TakeRunnable() {
  const int limit = options_.quotas.max_running_per_user;
  std::map<std::string, int> running;
  if (limit > 0) {
    for (const auto& [n, e] : jobs_)
      if (e->job.state() == v1::JOB_STATE_RUNNING) ++running[e->job.owner()];
  }
  for (auto it = pending_.begin(); it != pending_.end(); ++it) {
    std::shared_ptr<Entry> e = jobs_.at(*it);
    if (limit > 0 && running[e->job.owner()] >= limit) continue;  // that user waits, not others
    pending_.erase(it);
    return e;
  }
  return nullptr;
}

void JobQueue::WorkerLoop() {
  // Simulation threads (this one and the OpenMP team it starts, which inherits it) run at a lower
  // priority than the gRPC threads, so that the service answers promptly while jobs use every core.
  if (options_.worker_nice > 0 &&
      setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), options_.worker_nice) != 0)
    spdlog::warn("cannot lower the workers' priority: {}", std::strerror(errno));
  while (true) {
    std::shared_ptr<Entry> entry;
    {
      std::unique_lock<std::mutex> lock(mu_);
      work_cv_.wait(lock, [&] { return shutting_down_ || (entry = TakeRunnable()) != nullptr; });
      if (shutting_down_) {
        if (entry) pending_.push_front(JobNumber(entry->job.id()));
        return;
      }
      entry->job.set_attempts(entry->job.attempts() + 1);
      entry->job.set_engine_build(EngineBuildId());
      SetState(*entry, v1::JOB_STATE_RUNNING, "");
    }
    RunOne(entry);
  }
}

std::unique_ptr<CheckpointReader> JobQueue::StartingPoint(Entry& entry,
                                                          JobCheckpointer& checkpointer) {
  // A RUNNING event that says where the job starts from; persisted with the job.
  auto announce = [&](const std::string& message) {
    std::lock_guard<std::mutex> lock(mu_);
    v1::JobEvent ev;
    ev.set_state(v1::JOB_STATE_RUNNING);
    ev.set_message(Scrub(message));
    PushEvent(entry, std::move(ev));
    (void)store_->Update(entry.job);
    spdlog::info("job {}: {}", entry.job.id(), message);
  };
  if (std::unique_ptr<CheckpointReader> r = checkpointer.OpenForResume()) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      entry.job.set_resumes(static_cast<int32_t>(checkpointer.resumes()));
      entry.job.set_checkpoint_step(checkpointer.last_step());
      entry.job.set_checkpoint_time_s(checkpointer.last_time_s());
    }
    announce("resumed from checkpoint at step " + std::to_string(checkpointer.last_step()) +
             " (t = " + std::to_string(checkpointer.last_time_s()) + " s; resume " +
             std::to_string(checkpointer.resumes()) + ")");
    return r;
  }
  if (std::unique_ptr<CheckpointReader> r = checkpointer.OpenSettledBed()) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      entry.job.set_settled_bed_reused(true);
    }
    announce("settling skipped: settled bed " + checkpointer.bed_path() + " reused");
    return r;
  }
  return nullptr;
}

void JobQueue::RunOne(const std::shared_ptr<Entry>& entry) {
  const std::string id = entry->job.id();
  spdlog::info("job {} started (attempt {}, {} threads)", id, entry->job.attempts(),
               entry->config.threads);
  const std::string beds = options_.share_settled_beds
                               ? (std::filesystem::path(options_.data_dir) / "beds").string()
                               : "";
  JobCheckpointer checkpointer(CheckpointPath(id), options_.checkpoint_interval_s, id,
                               entry->job.spec(), entry->config, beds);
  std::unique_ptr<CheckpointReader> resume = StartingPoint(*entry, checkpointer);
  Failpoint("job-started");  // RUNNING, nothing computed or saved yet
  Observer observer(this, entry.get(), &checkpointer);
  const std::string path = ResultPath(id);
  auto writing = [&] {
    v1::JobEvent ev;
    std::lock_guard<std::mutex> lock(mu_);
    v1::Progress* p = entry->job.mutable_progress();
    p->set_phase(v1::PHASE_WRITING);
    *ev.mutable_progress() = *p;
    PushEvent(*entry, std::move(ev));
  };
  RunJobOptions run;
  run.job_id = id;
  run.resumes = checkpointer.resumes();
  run.resume = resume.get();
  run.writing = writing;
  StatusOr<ResultFileInfo> info =
      RunJobToFile(entry->job.spec(), entry->config, path, &observer, run);
  resume.reset();
  const bool interrupted = !info.ok() && info.status().code() == StatusCode::kCancelled &&
                           !entry->cancel_requested && interrupt_;
  if (!interrupted) checkpointer.Remove();

  std::lock_guard<std::mutex> lock(mu_);
  if (info.ok()) {
    entry->job.set_result_size_bytes(info->size_bytes);
    entry->job.set_result_sha256(info->sha256);
    entry->job.set_particle_count(info->particle_count);
    entry->job.set_wall_particle_count(info->wall_particle_count);
    SetState(*entry, v1::JOB_STATE_SUCCEEDED, "");
    spdlog::info("job {} succeeded", id);
  } else if (interrupted) {
    // Server shutdown: QUEUED in the store, so that the next server resumes it from the
    // checkpoint just written (RUNNING there would mean a crash, RecoverCrashed).
    SetState(*entry, v1::JOB_STATE_QUEUED,
             "requeued by a server shutdown at step " + std::to_string(checkpointer.last_step()));
    spdlog::warn("job {} interrupted by shutdown at step {}; it resumes from there at restart", id,
                 checkpointer.last_step());
  } else if (info.status().code() == StatusCode::kCancelled) {
    SetState(*entry, v1::JOB_STATE_CANCELLED, "cancelled while running");
    spdlog::info("job {} cancelled", id);
  } else {
    SetState(*entry, v1::JOB_STATE_FAILED, info.status().message());
    spdlog::warn("job {} failed: {}", id, info.status().message());
  }
  work_cv_.notify_all();  // its owner may now be below max_running_per_user
}

}  // namespace dem
