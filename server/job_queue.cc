#include "server/job_queue.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "common/sha256.h"
#include "core/run/run_simulation.h"
#include "server/failpoint.h"
#include "server/job_checkpointer.h"
#include "server/job_runner.h"
#include "server/provenance.h"
#include "server/result_writer.h"

namespace dem {

bool IsTerminal(v1::JobState s) {
  return s == v1::JOB_STATE_SUCCEEDED || s == v1::JOB_STATE_FAILED || s == v1::JOB_STATE_CANCELLED;
}

double UnixNow() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

struct JobQueue::Entry {
  v1::Job job;
  SimConfig config;
  std::deque<v1::JobEvent> events;  // the last max_events_per_job events
  uint64_t next_seq = 1;
  std::atomic<bool> cancel_requested{false};
};

// Bridges the engine's callbacks (on the worker thread) to the job's event log.
class JobQueue::Observer : public RunObserver {
 public:
  Observer(JobQueue* queue, Entry* entry, JobCheckpointer* checkpointer)
      : queue_(queue), entry_(entry), checkpointer_(checkpointer) {}

  void OnProgress(const RunProgress& p) override {
    v1::JobEvent ev;
    v1::Progress* out = ev.mutable_progress();
    out->set_phase(static_cast<v1::Phase>(p.phase));
    out->set_step(p.step);
    out->set_total_steps(p.total_steps);
    out->set_simulated_time_s(p.simulated_time_s);
    out->set_wall_time_s(p.wall_time_s);
    const double rate = p.step > 0 ? p.wall_time_s / static_cast<double>(p.step) : 0.0;
    out->set_eta_s(p.step > 0
                       ? rate * static_cast<double>(std::max<int64_t>(0, p.total_steps - p.step))
                       : -1.0);
    out->set_particle_steps_per_second(p.particle_steps_per_second);
    out->set_kinetic_energy_j(p.kinetic_energy_j);
    out->set_max_overlap_ratio(p.max_overlap_ratio);
    out->set_revolutions(p.revolutions);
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
    v1::MeanFieldFrame* out = ev.mutable_frame();
    out->set_window_start_s(f.window_start_s);
    out->set_window_end_s(f.window_end_s);
    out->set_samples(f.samples);
    out->set_angle_of_repose_deg(f.angle_of_repose_deg);
    out->set_flowing_layer_thickness_m(f.flowing_layer_thickness_m);
    out->set_surface_speed_m_s(f.surface_speed_m_s);
    out->set_slice_ny(f.slice_ny);
    out->set_slice_nz(f.slice_nz);
    out->set_slice_cell(f.slice_cell);
    out->mutable_slice_compacity()->Add(f.slice_compacity.begin(), f.slice_compacity.end());
    out->mutable_slice_vy()->Add(f.slice_vy.begin(), f.slice_vy.end());
    out->mutable_slice_vz()->Add(f.slice_vz.begin(), f.slice_vz.end());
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
    if (job.state() == v1::JOB_STATE_RUNNING || job.state() == v1::JOB_STATE_QUEUED) {
      job.set_state(v1::JOB_STATE_QUEUED);
      job.clear_progress();  // the last attempt's; the next one reports its own
      q->pending_.push_back(job.id());
      ++requeued;
      (void)q->store_->Update(job);
    }
    entry->next_seq = job.last_event_seq() + 1;
    entry->job = std::move(job);
    v1::JobEvent ev;
    ev.set_state(entry->job.state());
    ev.set_message(entry->job.message());
    q->PushEvent(*entry, std::move(ev));
    q->jobs_[entry->job.id()] = std::move(entry);
  }
  spdlog::info("job store {}: {} jobs, {} requeued", q->options_.data_dir, q->jobs_.size(),
               requeued);
  return q;
}

JobQueue::JobQueue(JobQueueOptions options, std::unique_ptr<JobStore> store)
    : options_(std::move(options)), store_(std::move(store)) {}

JobQueue::~JobQueue() { Shutdown(); }

void JobQueue::Start() {
  std::lock_guard<std::mutex> lock(mu_);
  if (!workers_.empty() || shutting_down_) return;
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
  event_cv_.notify_all();
  for (std::thread& t : workers_) t.join();
  workers_.clear();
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
  entry.job.set_last_event_seq(entry.next_seq);
  event.set_seq(entry.next_seq++);
  entry.events.push_back(std::move(event));
  while (entry.events.size() > options_.max_events_per_job) entry.events.pop_front();
  event_cv_.notify_all();
}

void JobQueue::SetState(Entry& entry, v1::JobState state, const std::string& message) {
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
  for (const auto& [id, e] : jobs_) {
    const v1::Job& j = e->job;
    std::error_code ec;
    if (j.state() == v1::JOB_STATE_SUCCEEDED && j.spec_sha256() == spec_sha256 &&
        j.engine_build() == EngineBuildId() && std::filesystem::exists(ResultPath(id), ec))
      return e.get();
  }
  return nullptr;
}

bool JobQueue::TakeCachedResult(Entry& entry, const Entry& twin) {
  namespace fs = std::filesystem;
  const std::string id = entry.job.id(), from = twin.job.id();
  for (auto [src, dst] : {std::pair{ResultPath(from), ResultPath(id)},
                          std::pair{XdmfPathFor(ResultPath(from)), XdmfPathFor(ResultPath(id))}}) {
    std::error_code ec;
    if (!fs::exists(src, ec)) continue;
    // A link, never a copy: this runs on a gRPC thread under mu_.
    fs::create_hard_link(src, dst, ec);
    if (ec) {
      spdlog::warn("job {}: cannot reuse the result of {} ({}); running it", id, from,
                   ec.message());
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

StatusOr<v1::Job> JobQueue::Submit(const v1::JobSpec& spec, bool new_run) {
  StatusOr<SimConfig> config = SpecToConfig(spec, options_.limits);
  if (!config.ok()) return config.status();
  auto entry = std::make_shared<Entry>();
  entry->config = *config;
  v1::Job& job = entry->job;
  *job.mutable_spec() = spec;
  job.set_state(v1::JOB_STATE_QUEUED);
  job.set_created_unix_s(UnixNow());
  job.set_particle_count(BedParticleCount(*config));
  job.set_wall_particle_count(EstimatedWallParticleCount(*config));
  job.set_spec_sha256(Sha256::Hex(EffectiveSpecJson(spec, *config)));
  std::lock_guard<std::mutex> lock(mu_);
  if (shutting_down_) return Status(StatusCode::kUnavailable, "server is shutting down");
  v1::JobEvent ev;
  ev.set_state(v1::JOB_STATE_QUEUED);
  PushEvent(*entry, std::move(ev));  // before Insert, so the stored record counts this event
  Status s = store_->Insert(&job);
  if (!s.ok()) return s;
  jobs_[job.id()] = entry;
  if (!new_run) {
    const Entry* twin = FindFinishedTwin(job.spec_sha256());
    if (twin != nullptr && TakeCachedResult(*entry, *twin)) return job;
  }
  pending_.push_back(job.id());
  work_cv_.notify_one();
  spdlog::info("job {} queued: fill {} roughness {} m rpm {} d {} m, {} particles", job.id(),
               spec.fill(), spec.roughness(), spec.rpm(), spec.d(), job.particle_count());
  return job;
}

StatusOr<v1::Job> JobQueue::Get(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = jobs_.find(id);
  if (it == jobs_.end()) return Status(StatusCode::kNotFound, "no job with id '" + id + "'");
  return it->second->job;
}

std::vector<v1::Job> JobQueue::List(v1::JobState state, int limit) const {
  if (limit <= 0) limit = 1000;
  std::vector<v1::Job> out;
  std::lock_guard<std::mutex> lock(mu_);
  for (auto it = jobs_.rbegin(); it != jobs_.rend() && static_cast<int>(out.size()) < limit; ++it) {
    if (state == v1::JOB_STATE_UNSPECIFIED || it->second->job.state() == state)
      out.push_back(it->second->job);
  }
  return out;
}

StatusOr<v1::Job> JobQueue::Cancel(const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = jobs_.find(id);
  if (it == jobs_.end()) return Status(StatusCode::kNotFound, "no job with id '" + id + "'");
  Entry& e = *it->second;
  if (IsTerminal(e.job.state())) {
    return Status(StatusCode::kFailedPrecondition,
                  "job " + id + " has already ended (" + v1::JobState_Name(e.job.state()) + ")");
  }
  e.cancel_requested = true;
  if (e.job.state() == v1::JOB_STATE_QUEUED) {
    pending_.erase(std::remove(pending_.begin(), pending_.end(), id), pending_.end());
    SetState(e, v1::JOB_STATE_CANCELLED, "cancelled while queued");
  }
  // A running job sees cancel_requested at its next guard check; its worker records CANCELLED.
  spdlog::info("job {} cancel requested", id);
  return e.job;
}

Status JobQueue::Watch(const std::string& id, uint64_t from_seq,
                       const std::function<bool(const v1::JobEvent&)>& write,
                       const std::function<bool()>& stop) const {
  std::shared_ptr<Entry> entry;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = jobs_.find(id);
    if (it == jobs_.end()) return Status(StatusCode::kNotFound, "no job with id '" + id + "'");
    entry = it->second;
  }
  uint64_t next = std::max<uint64_t>(from_seq, 1);
  while (true) {
    std::vector<v1::JobEvent> batch;
    bool ended;
    {
      std::unique_lock<std::mutex> lock(mu_);
      event_cv_.wait_for(lock, std::chrono::milliseconds(250), [&] {
        return shutting_down_ || entry->next_seq > next || IsTerminal(entry->job.state());
      });
      for (const v1::JobEvent& ev : entry->events) {
        if (ev.seq() >= next) batch.push_back(ev);
      }
      ended = IsTerminal(entry->job.state());
      // A watcher that asks past the end of a finished job still learns how it ended.
      if (batch.empty() && ended && !entry->events.empty() && next >= entry->next_seq) {
        batch.push_back(entry->events.back());
      }
      if (shutting_down_ && batch.empty()) {
        return Status(StatusCode::kUnavailable,
                      "server is shutting down; resume with from_seq = " + std::to_string(next));
      }
    }
    for (const v1::JobEvent& ev : batch) {
      if (!write(ev)) return Status::Ok();
      next = ev.seq() + 1;
    }
    if (ended && next >= entry->next_seq) return Status::Ok();
    if (stop()) return Status::Ok();
  }
}

StatusOr<JobQueue::ResultRef> JobQueue::Result(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = jobs_.find(id);
  if (it == jobs_.end()) return Status(StatusCode::kNotFound, "no job with id '" + id + "'");
  const v1::Job& job = it->second->job;
  if (job.state() != v1::JOB_STATE_SUCCEEDED) {
    return Status(StatusCode::kFailedPrecondition,
                  "job " + id + " has no result: it is " + v1::JobState_Name(job.state()));
  }
  return ResultRef{ResultPath(id), job.result_size_bytes(), job.result_sha256()};
}

void JobQueue::WorkerLoop() {
  while (true) {
    std::shared_ptr<Entry> entry;
    {
      std::unique_lock<std::mutex> lock(mu_);
      work_cv_.wait(lock, [&] { return shutting_down_ || !pending_.empty(); });
      if (shutting_down_) return;
      entry = jobs_.at(pending_.front());
      pending_.pop_front();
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
    ev.set_message(message);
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
    // Server shutdown: leave it RUNNING in the store so that the next server resumes it from the
    // checkpoint just written.
    (void)store_->Update(entry->job);
    spdlog::warn("job {} interrupted by shutdown at step {}; it resumes from there at restart", id,
                 checkpointer.last_step());
  } else if (info.status().code() == StatusCode::kCancelled) {
    SetState(*entry, v1::JOB_STATE_CANCELLED, "cancelled while running");
    spdlog::info("job {} cancelled", id);
  } else {
    SetState(*entry, v1::JOB_STATE_FAILED, info.status().message());
    spdlog::warn("job {} failed: {}", id, info.status().message());
  }
}

}  // namespace dem
