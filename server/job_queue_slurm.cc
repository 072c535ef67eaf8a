// The Slurm backend of the JobQueue: instead of running jobs on worker threads, one thread hands
// pending jobs to sbatch (as `demd run` of the job on the shared data dir; a sweep's jobs as one
// job array) and follows them with squeue. The batch job appends its progress to an events file
// and writes demd run's exit code next to it; this loop turns both into the job's events and its
// final state. A batch job stopped at its time limit has checkpointed (exit 75) and is submitted
// again, to resume where it stopped. demd itself may stop and start meanwhile: jobs in Slurm keep
// running, and the next demd on the data dir follows them again (their batch_job_id is stored).
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <google/protobuf/util/json_util.h>
#include <spdlog/spdlog.h>

#include "common/sha256.h"
#include "server/job_queue.h"
#include "server/job_queue_entry.h"
#include "server/run_events.h"
#include "server/subprocess.h"

namespace dem {
namespace {

namespace fs = std::filesystem;

// A sweep's jobs arrive one SubmitJob at a time: wait this long after the newest before making
// them one array, so that a sweep being submitted is not split.
constexpr double kSweepGatherS = 1.0;
// squeue may briefly not list a job it just accepted, or list it after the end of MinJobAge: a
// batch job missing from this many polls in a row, with no exit code written, is lost.
constexpr int kMissingPollsLost = 5;
// Resubmissions after a time limit in a row that did not advance the job before it fails.
constexpr int kMaxStalledResubmits = 3;

int ReadExitCode(const std::string& path) {
  std::ifstream in(path);
  int code = -1;
  if (!(in >> code)) return -1;
  return code;
}

// The last line demd run wrote about why it stopped ("demd run: job failed: ..."), for messages.
std::string LastRunMessage(const std::string& log) {
  std::ifstream in(log);
  std::string last;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("demd run:", 0) == 0) last = line.substr(10);
  return last;
}

}  // namespace

std::string JobQueue::SlurmScriptPath() const { return data_dir_abs_ + "/slurm/run-job.sh"; }

void JobQueue::SlurmLoop() {
  const std::string& data = data_dir_abs_;
  std::error_code ec;
  fs::create_directories(data + "/slurm", ec);
  {
    // Rewritten at each start: the script names this server's demd and limits.
    const std::string tmp = SlurmScriptPath() + ".tmp";
    std::ofstream(tmp) << BatchScript(
        data, options_.slurm.demd_path, options_.checkpoint_interval_s,
        options_.limits.max_bed_particles, options_.limits.max_wall_particles);
    fs::permissions(tmp, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec, ec);
    fs::rename(tmp, SlurmScriptPath(), ec);
    if (ec) spdlog::error("cannot write {}: {}", SlurmScriptPath(), ec.message());
  }
  // A submission wakes the loop (work_cv_) to hand the job on at once; squeue runs at most once
  // per poll interval, however many jobs arrive.
  const auto interval = std::chrono::duration<double>(options_.slurm.poll_interval_s);
  auto next_poll = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mu_);
  while (!shutting_down_) {
    lock.unlock();
    SlurmSubmitPending();
    if (std::chrono::steady_clock::now() >= next_poll) {
      SlurmPoll();
      next_poll = std::chrono::steady_clock::now() +
                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(interval);
    }
    lock.lock();
    // Pending sweep jobs wait out their gather time; wake for them, else at the next poll.
    const auto wake = pending_.empty() ? next_poll
                                       : std::min(next_poll, std::chrono::steady_clock::now() +
                                                                 std::chrono::milliseconds(250));
    work_cv_.wait_until(lock, wake);
  }
}

void JobQueue::SlurmSubmitPending() {
  // Owner, threads and sweep label: the jobs of one array.
  std::map<std::tuple<std::string, int, std::string>, std::vector<std::shared_ptr<Entry>>> groups;
  {
    std::lock_guard<std::mutex> lock(mu_);
    const double now = UnixNow();
    std::map<std::string, double> newest;  // per sweep label
    for (int64_t n : pending_) {
      const v1::Job& j = jobs_.at(n)->job;
      if (!j.sweep().empty()) newest[j.sweep()] = std::max(newest[j.sweep()], j.created_unix_s());
    }
    for (auto it = pending_.begin(); it != pending_.end();) {
      std::shared_ptr<Entry> e = jobs_.at(*it);
      const std::string& sweep = e->job.sweep();
      if (!sweep.empty() && now - newest[sweep] < kSweepGatherS) {
        ++it;
        continue;
      }
      // A resubmission runs alone: its siblings may have ended long ago.
      const std::string key = e->job.attempts() == 0 ? sweep : "";
      groups[{e->job.owner(), e->config.threads, key}].push_back(e);
      it = pending_.erase(it);
    }
  }
  for (auto& [key, entries] : groups) {
    if (std::get<2>(key).empty()) {
      for (const auto& e : entries) SlurmSubmit({e});
    } else {
      SlurmSubmit(entries);
    }
  }
}

void JobQueue::SlurmSubmit(const std::vector<std::shared_ptr<Entry>>& entries) {
  const std::string& data = data_dir_abs_;
  BatchRequest request;
  double eta_s = 0.0;
  int64_t memory = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& e : entries) {
      request.job_ids.push_back(e->job.id());
      request.cpus_per_task = e->config.threads;
      memory = std::max(memory, e->job.memory_estimate_bytes());
      Throughput t = MeasuredThroughput(e->config.threads);
      const double rate =
          t.jobs > 0 ? t.particle_steps_per_second
                     : options_.slurm.assumed_particle_steps_per_thread_s * e->config.threads;
      eta_s = std::max(eta_s, static_cast<double>(e->job.estimated_particle_steps()) / rate);
    }
  }
  request.memory_mb = MemoryMb(memory);
  request.time_minutes = TimeLimitMinutes(eta_s, options_.slurm);
  std::error_code ec;
  for (const auto& e : entries) {
    const BatchJobFiles files = FilesOf(data, e->job.id());
    fs::create_directories(files.dir, ec);
    fs::remove(files.exit_code, ec);
    v1::JobSpec spec = e->job.spec();
    spec.set_threads(e->config.threads);  // the thread count is part of what makes it reproducible
    std::string json;
    (void)google::protobuf::util::MessageToJsonString(spec, &json);
    std::ofstream(files.spec) << json << "\n";
  }
  std::string map;
  if (entries.size() > 1) {
    map = data + "/slurm/array-" + request.job_ids.front() + ".ids";
    std::ofstream out(map);
    for (const std::string& id : request.job_ids) out << id << "\n";
  }
  std::vector<std::string> argv = {options_.slurm.sbatch};
  for (std::string& a : SbatchArgs(options_.slurm, request, data, SlurmScriptPath(), map))
    argv.push_back(std::move(a));
  StatusOr<CommandResult> ran = RunCommand(argv);
  StatusOr<std::string> slurm_id =
      !ran.ok()             ? StatusOr<std::string>(ran.status())
      : ran->exit_code != 0 ? StatusOr<std::string>(InvalidArgument(
                                  "sbatch refused it (exit " + std::to_string(ran->exit_code) +
                                  "): " + ran->err.substr(0, ran->err.find_last_not_of("\n") + 1)))
                            : ParseSbatchOutput(ran->out);
  std::lock_guard<std::mutex> lock(mu_);
  for (size_t i = 0; i < entries.size(); ++i) {
    Entry& e = *entries[i];
    if (e.job.state() != v1::JOB_STATE_QUEUED) continue;  // cancelled meanwhile
    if (!slurm_id.ok() && slurm_id.status().code() == StatusCode::kUnavailable) {
      // Slurm did not answer: try again at the next poll.
      pending_.push_back(JobNumber(e.job.id()));
      spdlog::error("job {}: {}; retrying", e.job.id(), slurm_id.status().message());
      continue;
    }
    if (!slurm_id.ok()) {
      SetState(e, v1::JOB_STATE_FAILED, slurm_id.status().message());
      spdlog::warn("job {}: {}", e.job.id(), slurm_id.status().message());
      continue;
    }
    const std::string batch = entries.size() > 1 ? *slurm_id + "_" + std::to_string(i) : *slurm_id;
    e.job.set_batch_job_id(batch);
    e.job.set_attempts(e.job.attempts() + 1);
    e.job.set_engine_build(EngineBuildId());
    e.missing_polls = 0;
    e.scancel_sent = false;
    SetState(e, v1::JOB_STATE_QUEUED, "pending in Slurm as job " + batch);
    spdlog::info("job {} submitted to Slurm as {} (cpus {}, mem {} MB, time {} min)", e.job.id(),
                 batch, request.cpus_per_task, request.memory_mb, request.time_minutes);
  }
  if (ran.ok() && ran->exit_code == 0) spdlog::debug("{}: {}", CommandLine(argv), ran->out);
}

// What one poll learns of a batch job from squeue and the shared files. It is gathered without
// mu_: reading an events file and hashing a result of hundreds of MB take long enough to stall
// every gRPC call that needs the lock.
struct JobQueue::SlurmObservation {
  std::shared_ptr<Entry> entry;
  std::string batch;          // the entry's batch_job_id when the poll began
  int64_t events_offset = 0;  // where its events file is read to, after `events`
  std::vector<v1::JobEvent> events;
  bool listed = false;  // squeue knows the job
  SlurmJobStatus slurm;
  int exit_code = -1;  // demd run's, -1 before it wrote one
  bool ended = false;  // squeue says it ended (a job gone from squeue is decided under mu_)
  StatusOr<std::string> result_sha256 = Unavailable("not read");
  int64_t result_size_bytes = 0;
  std::string run_message;  // demd run's last word on why it stopped
};

void JobQueue::SlurmPoll() {
  std::vector<std::string> cancel;
  std::vector<SlurmObservation> seen;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& [n, e] : jobs_) {
      if (IsTerminal(e->job.state()) || e->job.batch_job_id().empty()) continue;
      SlurmObservation& o = seen.emplace_back();
      o.entry = e;
      o.batch = e->job.batch_job_id();
      o.events_offset = e->events_offset;
      if (e->cancel_requested && !e->scancel_sent) {
        cancel.push_back(e->job.batch_job_id());
        e->scancel_sent = true;
      }
    }
  }
  if (seen.empty()) return;
  if (!cancel.empty()) {
    std::vector<std::string> argv = {options_.slurm.scancel};
    argv.insert(argv.end(), cancel.begin(), cancel.end());
    StatusOr<CommandResult> ran = RunCommand(argv);
    if (!ran.ok() || ran->exit_code != 0)
      spdlog::warn("{}: {}", CommandLine(argv), ran.ok() ? ran->err : ran.status().message());
  }
  // Every job of this user, ended ones included (for MinJobAge): no error for an id Slurm forgot.
  StatusOr<CommandResult> ran =
      RunCommand({options_.slurm.squeue, "--me", "-h", "-r", "-t", "all", "-o", "%i|%T|%r"});
  if (!ran.ok() || ran->exit_code != 0) {
    spdlog::warn("squeue failed: {}", ran.ok() ? ran->err : ran.status().message());
    return;  // nothing is concluded from a failed poll
  }
  const std::map<std::string, SlurmJobStatus> slurm = ParseSqueue(ran->out);
  // The files after squeue: a job that squeue saw ended has written all it will write.
  for (SlurmObservation& o : seen) {
    auto it = slurm.find(o.batch);
    o.listed = it != slurm.end();
    if (o.listed) o.slurm = it->second;
    o.ended = o.listed && PhaseOf(o.slurm.state) == SlurmPhase::kEnded;
    ObserveBatchFiles(o);
  }
  std::vector<v1::Job> changed;
  std::lock_guard<std::mutex> lock(mu_);
  for (SlurmObservation& o : seen) {
    Entry& entry = *o.entry;
    // Resubmitted or ended meanwhile (a poll is the only writer, but a restart of the entry's
    // batch job by this same loop is still possible between two polls).
    if (IsTerminal(entry.job.state()) || entry.job.batch_job_id() != o.batch) continue;
    const uint64_t seq_before = entry.job.last_event_seq();
    TakeBatchEvents(entry, o);
    if (!o.listed) {
      // Gone from squeue: ended beyond MinJobAge, or lost with its node.
      if (o.exit_code >= 0 || ++entry.missing_polls >= kMissingPollsLost) SlurmFinish(entry, o);
      continue;
    }
    entry.missing_polls = 0;
    const SlurmPhase phase = PhaseOf(o.slurm.state);
    if (phase == SlurmPhase::kRunning && entry.job.state() == v1::JOB_STATE_QUEUED) {
      SetState(entry, v1::JOB_STATE_RUNNING, "running in Slurm as job " + o.batch);
    } else if (phase == SlurmPhase::kEnded) {
      SlurmFinish(entry, o);
    } else if (entry.job.last_event_seq() != seq_before) {
      changed.push_back(entry.job);
    }
  }
  for (const v1::Job& j : changed) (void)store_->Update(j);  // the event numbering, durably
}

void JobQueue::ObserveBatchFiles(SlurmObservation& o) const {
  const std::string& id = o.entry->job.id();
  const BatchJobFiles files = FilesOf(data_dir_abs_, id);
  o.events = ReadNewEvents(files.events, &o.events_offset);
  o.exit_code = ReadExitCode(files.exit_code);
  // Hashed only when this poll may end the job: squeue says it ended, or forgot it after it wrote
  // its exit code.
  if (o.exit_code == 0 && (o.ended || !o.listed)) {
    const std::string path = ResultPath(id);
    o.result_sha256 = Sha256HexOfFile(path);
    std::error_code ec;
    o.result_size_bytes = static_cast<int64_t>(fs::file_size(path, ec));
  }
  if (o.exit_code > 0) o.run_message = LastRunMessage(files.log);
}

void JobQueue::TakeBatchEvents(Entry& entry, SlurmObservation& o) {
  entry.events_offset = o.events_offset;
  for (v1::JobEvent& ev : o.events) {
    if (ev.has_progress()) *entry.job.mutable_progress() = ev.progress();
    if (!ev.has_progress() && !ev.has_frame()) continue;  // states are demd's to say
    ev.clear_seq();
    PushEvent(entry, std::move(ev));
  }
  o.events.clear();
}

void JobQueue::SlurmFinish(Entry& entry, const SlurmObservation& o) {
  const std::string id = entry.job.id(), batch = o.batch;
  const std::string& slurm_state = o.slurm.state;
  const std::string& reason = o.slurm.reason;
  const int exit_code = o.exit_code;
  const std::string slurm = "Slurm job " + batch + (slurm_state.empty() ? "" : " " + slurm_state) +
                            (reason.empty() || reason == "None" ? "" : " (" + reason + ")");
  std::error_code ec;
  if (entry.cancel_requested) {
    fs::remove(CheckpointPath(id), ec);
    SetState(entry, v1::JOB_STATE_CANCELLED, "cancelled while running (" + slurm + ")");
    spdlog::info("job {} cancelled ({})", id, slurm);
  } else if (exit_code == 0) {
    if (!o.result_sha256.ok()) {
      SetState(entry, v1::JOB_STATE_FAILED,
               slurm + " ended well but its result is unreadable: " +
                   o.result_sha256.status().message());
      return;
    }
    entry.job.set_result_size_bytes(o.result_size_bytes);
    entry.job.set_result_sha256(*o.result_sha256);
    SetState(entry, v1::JOB_STATE_SUCCEEDED, "");
    spdlog::info("job {} succeeded ({})", id, slurm);
  } else if (slurm_state == "CANCELLED") {
    // scancel by someone else: demd run has checkpointed on its SIGTERM, but nobody wants a rerun.
    fs::remove(CheckpointPath(id), ec);
    SetState(entry, v1::JOB_STATE_CANCELLED, slurm + ", cancelled outside demd (scancel)");
  } else if ((exit_code < 0 && slurm_state.empty()) ||
             ((exit_code == 75 || exit_code < 0) &&
              (slurm_state == "NODE_FAIL" || slurm_state == "BOOT_FAIL" ||
               reason == "JobLaunchFailure"))) {
    // The node, not the job: run it again (from its checkpoint), up to --max-crashes times.
    SlurmResubmit(entry,
                  slurm_state.empty() ? slurm + " was lost (no longer in squeue, no exit code)"
                  : exit_code == 75   ? slurm + ", checkpointed on its SIGTERM"
                                      : slurm,
                  true);
  } else if (exit_code == 75 ||
             (exit_code < 0 && (slurm_state == "TIMEOUT" || slurm_state == "PREEMPTED"))) {
    SlurmResubmit(
        entry,
        slurm + (slurm_state == "PREEMPTED" ? " was preempted" : " stopped at its time limit"),
        false);
  } else if (slurm_state == "OUT_OF_MEMORY") {
    SetState(entry, v1::JOB_STATE_FAILED,
             slurm + ": out of memory, above --mem=" +
                 std::to_string(MemoryMb(entry.job.memory_estimate_bytes())) +
                 "M (1.25 x the estimate + 256 MiB); pass more with demd --slurm-sbatch-arg");
  } else {
    const std::string& why = o.run_message;
    SetState(entry, v1::JOB_STATE_FAILED,
             slurm +
                 (exit_code < 0 ? ", before demd run wrote its exit code"
                                : ", demd run exit " + std::to_string(exit_code)) +
                 (why.empty() ? "" : ": " + why));
    spdlog::warn("job {} failed: {}", id, entry.job.message());
  }
}

void JobQueue::SlurmResubmit(Entry& entry, const std::string& why, bool counts_as_crash) {
  const int64_t step = entry.job.progress().step();
  entry.stalled_resubmits = step > entry.resubmitted_at_step ? 0 : entry.stalled_resubmits + 1;
  entry.resubmitted_at_step = step;
  if (counts_as_crash) entry.job.set_crashes(entry.job.crashes() + 1);
  const bool crashed_out = options_.max_crashes > 0 && entry.job.crashes() >= options_.max_crashes;
  if (crashed_out || entry.stalled_resubmits >= kMaxStalledResubmits) {
    SetState(entry, v1::JOB_STATE_FAILED,
             why + "; not submitted again: " +
                 (crashed_out ? std::to_string(entry.job.crashes()) +
                                    " batch jobs of it were lost (demd --max-crashes)"
                              : std::to_string(entry.stalled_resubmits) +
                                    " resubmissions in a row made no progress (time limit "
                                    "shorter than a checkpoint? see --slurm-max-time)"));
    spdlog::warn("job {}: {}", entry.job.id(), entry.job.message());
    return;
  }
  entry.job.set_resumes(entry.job.resumes() + 1);
  entry.job.clear_batch_job_id();
  SetState(entry, v1::JOB_STATE_QUEUED,
           why + "; submitted again, to resume from step " + std::to_string(step));
  spdlog::info("job {}: {}; resubmitting (resume from step {})", entry.job.id(), why, step);
  pending_.push_back(JobNumber(entry.job.id()));
}

}  // namespace dem
