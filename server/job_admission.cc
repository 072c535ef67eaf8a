// JobQueue's admission: a spec is validated, sized and estimated once (Prepare), then either
// queued (Submit) or described (DryRun), against the same quotas.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <spdlog/spdlog.h>

#include "common/sha256.h"
#include "core/run/memory_estimate.h"
#include "server/job_queue.h"
#include "server/job_queue_entry.h"
#include "server/provenance.h"
#include "server/spec_validation.h"

namespace dem {
namespace {

// Settling at its upper bound, then warm-up and window: what Progress.total_steps starts at.
int64_t EstimatedSteps(const SimConfig& c) {
  const double period = 60.0 / c.rpm;
  const double t = c.settle_time + (c.warmup_revolutions + c.sample_revolutions) * period;
  return static_cast<int64_t>(std::ceil(t / c.dt()));
}

std::string Sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

std::string GiB(double bytes) { return Sci(bytes / double(1 << 30)) + " GiB"; }

bool PrintableAscii(const std::string& s) {
  return std::all_of(s.begin(), s.end(), [](char c) { return c >= 0x21 && c <= 0x7e; });
}

bool SweepLabel(const std::string& s) {
  return s.size() <= 64 && std::all_of(s.begin(), s.end(), [](char c) {
           return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
         });
}

// Throughput is averaged over at most this many recent jobs: enough to smooth one job's noise,
// few enough to follow a change of load.
constexpr int kThroughputJobs = 8;

}  // namespace

StatusOr<JobQueue::Admission> JobQueue::Prepare(const v1::JobSpec& spec, const Caller& caller,
                                                const SubmitOptions& options) const {
  std::vector<FieldViolation> bad;
  if (options.request_id.size() > 128 || !PrintableAscii(options.request_id))
    bad.push_back({"request_id", "request_id must be at most 128 printable ASCII characters"});
  if (!SweepLabel(options.sweep))
    bad.push_back({"sweep", "sweep must be at most 64 characters of [A-Za-z0-9._-]"});
  StatusOr<SimConfig> config = SpecToConfig(spec, options_.limits);
  if (!config.ok()) {
    if (bad.empty()) return config.status();
    for (FieldViolation v : config.status().violations()) bad.push_back(std::move(v));
  }
  if (!bad.empty()) return InvalidSpec(std::move(bad));
  Admission a;
  a.config = *config;
  v1::Job& job = a.job;
  *job.mutable_spec() = spec;
  job.set_state(v1::JOB_STATE_QUEUED);
  job.set_created_unix_s(UnixNow());
  job.set_owner(caller.user);
  job.set_request_id(options.request_id);
  job.set_sweep(options.sweep);
  job.set_particle_count(BedParticleCount(a.config));
  job.set_wall_particle_count(EstimatedWallParticleCount(a.config));
  a.total_steps = EstimatedSteps(a.config);
  job.set_estimated_particle_steps(job.particle_count() * a.total_steps);
  MemoryEstimateOptions memory;
  memory.kept_frames = static_cast<int64_t>(options_.events.max_frames);
  const JobMemoryEstimate estimate =
      EstimateJobMemory(a.config, job.particle_count(), job.wall_particle_count(), memory);
  job.set_memory_estimate_bytes(estimate.total_bytes());
  a.memory_breakdown = estimate.Describe();
  job.set_spec_sha256(Sha256::Hex(EffectiveSpecJson(spec, a.config)));
  return a;
}

StatusOr<v1::Job> JobQueue::Submit(const v1::JobSpec& spec, bool new_run) {
  return Submit(spec, LocalAdmin(), SubmitOptions{new_run, "", ""});
}

StatusOr<v1::Job> JobQueue::Submit(const v1::JobSpec& spec, const Caller& caller,
                                   const SubmitOptions& options) {
  StatusOr<Submitted> s = SubmitOrReplay(spec, caller, options);
  if (!s.ok()) return s.status();
  return std::move(s->job);
}

StatusOr<JobQueue::Submitted> JobQueue::SubmitOrReplay(const v1::JobSpec& spec,
                                                       const Caller& caller,
                                                       const SubmitOptions& options) {
  StatusOr<Admission> admission = Prepare(spec, caller, options);
  if (!admission.ok()) return admission.status();
  auto entry = std::make_shared<Entry>();
  entry->config = admission->config;
  entry->log = std::make_shared<EventLog>(options_.events, 1, notifier_.get());
  entry->job = std::move(admission->job);
  v1::Job& job = entry->job;
  std::lock_guard<std::mutex> lock(mu_);
  if (shutting_down_) return Status(StatusCode::kUnavailable, "server is shutting down");
  // A retry: the job it created, whatever its spec.
  if (const v1::Job* earlier = FindReplay(options.request_id, caller))
    return Submitted{*earlier, true};
  if (Status q = CheckQuotas(job, caller, admission->memory_breakdown); !q.ok()) return q;
  v1::JobEvent ev;
  ev.set_state(v1::JOB_STATE_QUEUED);
  PushEvent(*entry, std::move(ev));  // before Insert, so the stored record counts this event
  Status s = store_->Insert(&job);
  if (!s.ok()) return s;
  jobs_[JobNumber(job.id())] = entry;
  if (!options.new_run) {
    const Entry* twin = FindFinishedTwin(job.spec_sha256());
    if (twin != nullptr && TakeCachedResult(*entry, *twin)) return Submitted{job, false};
  }
  pending_.push_back(JobNumber(job.id()));
  work_cv_.notify_one();
  spdlog::info("job {} queued for {}: fill {} roughness {} m rpm {} d {} m, {} particles", job.id(),
               job.owner(), spec.fill(), spec.roughness(), spec.rpm(), spec.d(),
               job.particle_count());
  return Submitted{job, false};
}

StatusOr<v1::DryRun> JobQueue::DryRun(const v1::JobSpec& spec, const Caller& caller,
                                      const SubmitOptions& options) const {
  StatusOr<Admission> a = Prepare(spec, caller, options);
  if (!a.ok()) return a.status();
  v1::DryRun out;
  *out.mutable_effective_spec() = EffectiveSpec(a->config, spec);
  out.set_particle_count(a->job.particle_count());
  out.set_wall_particle_count(a->job.wall_particle_count());
  out.set_total_steps(a->total_steps);
  out.set_estimated_particle_steps(a->job.estimated_particle_steps());
  out.set_memory_estimate_bytes(a->job.memory_estimate_bytes());
  out.set_memory_breakdown(a->memory_breakdown);
  out.set_spec_sha256(a->job.spec_sha256());
  std::lock_guard<std::mutex> lock(mu_);
  // A submission that would replay an earlier job queues nothing, so no quota can refuse it (a
  // rerun of a sweep whose own jobs fill the queue quota must not fail).
  if (const v1::Job* earlier = FindReplay(options.request_id, caller)) {
    out.set_replays(earlier->id());
  } else {
    if (Status q = CheckQuotas(a->job, caller, a->memory_breakdown, options.batch_jobs_before,
                               static_cast<double>(options.batch_particle_steps_before));
        !q.ok())
      return q;
  }
  const Throughput t = MeasuredThroughput(a->config.threads);
  out.set_particle_steps_per_second(t.particle_steps_per_second);
  out.set_throughput_jobs(t.jobs);
  if (t.particle_steps_per_second > 0)
    out.set_eta_s(static_cast<double>(a->job.estimated_particle_steps()) /
                  t.particle_steps_per_second);
  int ahead = 0;
  for (const auto& [n, e] : jobs_) ahead += IsTerminal(e->job.state()) ? 0 : 1;
  out.set_jobs_ahead(ahead);
  if (!options.new_run) {
    if (const Entry* twin = FindFinishedTwin(a->job.spec_sha256()))
      out.set_cached_from(twin->job.id());
  }
  return out;
}

const v1::Job* JobQueue::FindReplay(const std::string& request_id, const Caller& caller) const {
  if (request_id.empty()) return nullptr;
  for (auto it = jobs_.rbegin(); it != jobs_.rend(); ++it) {
    const v1::Job& earlier = it->second->job;
    if (earlier.request_id() == request_id && earlier.owner() == caller.user) return &earlier;
  }
  return nullptr;
}

JobQueue::Throughput JobQueue::MeasuredThroughput(int threads) const {
  // Jobs that ran here (not cached) and reported a rate: the newest kThroughputJobs with this
  // thread count, else the newest of any.
  for (const bool same_threads : {true, false}) {
    Throughput t;
    double sum = 0.0;
    for (auto it = jobs_.rbegin(); it != jobs_.rend() && t.jobs < kThroughputJobs; ++it) {
      const Entry& e = *it->second;
      const double rate = e.job.progress().particle_steps_per_second();
      if (!e.job.cached_from().empty() || !(rate > 0.0)) continue;
      if (same_threads && e.config.threads != threads) continue;
      sum += rate;
      ++t.jobs;
    }
    if (t.jobs > 0) {
      t.particle_steps_per_second = sum / t.jobs;
      return t;
    }
  }
  return {};
}

Status JobQueue::CheckQuotas(const v1::Job& job, const Caller& caller,
                             const std::string& memory_breakdown, int batch_jobs,
                             double batch_steps) const {
  const QuotaOptions& q = options_.quotas;
  const double steps = static_cast<double>(job.estimated_particle_steps());
  if (q.max_job_particle_steps > 0 && steps > q.max_job_particle_steps) {
    return ResourceExhausted("the job needs about " + Sci(steps) + " particle-steps (" +
                             std::to_string(job.particle_count()) +
                             " particles), above the limit per job of " +
                             Sci(q.max_job_particle_steps) + " (demd --max-job-particle-steps)");
  }
  const double bytes = static_cast<double>(job.memory_estimate_bytes());
  if (options_.max_job_memory_bytes > 0 && bytes > options_.max_job_memory_bytes) {
    return ResourceExhausted(
        "the job needs an estimated " + GiB(bytes) + " of memory, above the limit per job of " +
        GiB(options_.max_job_memory_bytes) + " (demd --max-job-memory): " + memory_breakdown);
  }
  int queued = 0;
  double day = 0.0;
  const double since = UnixNow() - 86400.0;
  for (const auto& [n, e] : jobs_) {
    const v1::Job& j = e->job;
    if (j.owner() != caller.user) continue;
    if (j.state() == v1::JOB_STATE_QUEUED) ++queued;
    if (j.created_unix_s() < since || !j.cached_from().empty()) continue;
    // An ended job counts what it ran; a live or successful one its estimate.
    const bool stopped = IsTerminal(j.state()) && j.state() != v1::JOB_STATE_SUCCEEDED;
    day += stopped ? static_cast<double>(j.progress().step()) * j.particle_count()
                   : static_cast<double>(j.estimated_particle_steps());
  }
  // A batch's earlier points, in the words of the refusal.
  auto batch = [](const std::string& what) {
    return what.empty() ? std::string() : " and this batch's earlier points " + what + " more";
  };
  if (q.max_queued_per_user > 0 &&
      static_cast<int64_t>(queued) + batch_jobs >= q.max_queued_per_user) {
    return ResourceExhausted("user " + caller.user + " has " + std::to_string(queued) +
                             " jobs queued" +
                             batch(batch_jobs > 0 ? std::to_string(batch_jobs) : "") +
                             ", the limit per user (demd --max-queued-per-user " +
                             std::to_string(q.max_queued_per_user) + ")");
  }
  if (q.max_user_particle_steps_per_day > 0 &&
      day + batch_steps + steps > q.max_user_particle_steps_per_day) {
    return ResourceExhausted(
        "user " + caller.user + " has submitted " + Sci(day) + " particle-steps in the last 24 h" +
        batch(batch_steps > 0 ? Sci(batch_steps) : "") + "; this job's " + Sci(steps) +
        " more would pass the limit per user per day of " + Sci(q.max_user_particle_steps_per_day) +
        " (demd --max-user-particle-steps-per-day)");
  }
  return Status::Ok();
}

}  // namespace dem
