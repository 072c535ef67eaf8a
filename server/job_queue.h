// The job queue of demd: a FIFO of validated jobs run by N worker threads, each job's live state
// and event log in memory, every state change written through to the JobStore. gRPC threads only
// call the cheap methods here (submit, look up, wait for events); simulations run on the workers.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/status.h"
#include "core/scene/sim_config.h"
#include "dem/v1/dem.pb.h"
#include "server/auth.h"
#include "server/checkpoint_file.h"
#include "server/event_log.h"
#include "server/job_checkpointer.h"
#include "server/job_store.h"
#include "server/slurm/slurm_batch.h"
#include "server/spec_validation.h"

namespace dem {

// What one user may hold and spend; each refusal is RESOURCE_EXHAUSTED naming the limit and its
// value. 0 = no limit.
struct QuotaOptions {
  int max_queued_per_user = 100;
  int max_running_per_user = 0;  // 0 = as many as there are workers
  // Bed particles x estimated steps: 1e13 is about a week of this engine on 2 cores.
  double max_job_particle_steps = 1e13;
  // Over the jobs a user submitted in the last 24 h (ended ones count the steps they ran).
  double max_user_particle_steps_per_day = 5e13;
};

struct JobQueueOptions {
  std::string data_dir;
  int workers = 1;
  ServerLimits limits;  // hardware_threads is the per-job share of the cores
  QuotaOptions quotas;
  // Largest memory estimate of a job accepted, bytes; 0 = no limit (demd sets a share of the
  // physical memory per worker).
  double max_job_memory_bytes = 0;
  EventLogLimits events;
  // Nice value of the worker threads (and their OpenMP teams): above the gRPC threads', so that
  // the service stays responsive while jobs load every core. 0 = same priority.
  int worker_nice = 10;
  // A job during which the server stopped abnormally this many times is FAILED, not run again.
  int max_crashes = 3;
  // Ended jobs (record, result, checkpoint) are deleted this long after they ended; 0 = kept.
  double retain_days = 0.0;
  // Wall time between checkpoints of a running job (DATA_DIR/checkpoints/ID.h5); each phase
  // change and a shutdown also write one.
  double checkpoint_interval_s = 600.0;
  // Settled beds shared between jobs that differ only in rpm, warm-up or window
  // (DATA_DIR/beds/<SettledBedKey>.h5): such a job skips settling, bit-identically.
  bool share_settled_beds = true;
  // Where jobs run: on this server's worker threads, or as Slurm batch jobs of `demd run` on the
  // shared data dir (server/job_queue_slurm.cc; docs/scale.md).
  enum class Backend { kLocal, kSlurm };
  Backend backend = Backend::kLocal;
  SlurmOptions slurm;
};

class JobQueue {
 public:
  // Opens (or creates) the data dir, loads the store and requeues jobs that were queued or running.
  static StatusOr<std::unique_ptr<JobQueue>> Open(JobQueueOptions options);
  ~JobQueue();

  // Starts the worker threads. Separate from Open so tests can inspect the queue before any work.
  void Start();
  // Stops the workers. Running jobs are interrupted and stay RUNNING in the store, so that the next
  // server on this data dir runs them again.
  void Shutdown();

  // Every call names its caller: a job of another user is NOT_FOUND unless the caller is admin.
  // The overloads without one act as the local admin (tests, `demd run`).
  struct SubmitOptions {
    // Run even when an identical job already succeeded on this build (else that job's result is
    // returned at once, as a new SUCCEEDED job marked cached_from).
    bool new_run = false;
    // Idempotency key: the caller's earlier job with this key is returned instead.
    std::string request_id;
    // Sweep label (Job.sweep), for ListJobsRequest.sweep.
    std::string sweep;
    // DryRun only: jobs and particle-steps that the caller's batch would queue before this one
    // (SubmitJobRequest.batch_jobs_before), counted by the quotas as already queued.
    int batch_jobs_before = 0;
    int64_t batch_particle_steps_before = 0;
  };
  StatusOr<v1::Job> Submit(const v1::JobSpec& spec, const Caller& caller,
                           const SubmitOptions& options);
  // Submit, saying whether the job is new or the earlier one of options.request_id (replayed:
  // nothing queued, the job in its current state).
  struct Submitted {
    v1::Job job;
    bool replayed = false;
  };
  StatusOr<Submitted> SubmitOrReplay(const v1::JobSpec& spec, const Caller& caller,
                                     const SubmitOptions& options);
  // What Submit would queue, and its cost, without queuing it: the same validation and quotas,
  // and an ETA from the throughput of the jobs this server ran.
  StatusOr<v1::DryRun> DryRun(const v1::JobSpec& spec, const Caller& caller,
                              const SubmitOptions& options) const;
  StatusOr<v1::Job> Submit(const v1::JobSpec& spec, bool new_run = false);
  StatusOr<v1::Job> Get(const std::string& id, const Caller& caller) const;
  StatusOr<v1::Job> Get(const std::string& id) const;

  struct ListPage {
    std::vector<v1::Job> jobs;
    std::string next_page_token;
  };
  // Newest first (by job number); `limit` <= 0 means 100.
  StatusOr<ListPage> List(const v1::ListJobsRequest& request, const Caller& caller) const;
  std::vector<v1::Job> List(v1::JobState state, int limit) const;
  StatusOr<v1::Job> Cancel(const std::string& id, const Caller& caller);
  StatusOr<v1::Job> Cancel(const std::string& id);
  // Removes an ended job's record, result and checkpoint; returns the bytes freed.
  StatusOr<int64_t> Delete(const std::string& id, const Caller& caller);

  // The job's event log, for watchers (the gRPC reactor subscribes to it).
  StatusOr<std::shared_ptr<EventLog>> Events(const std::string& id, const Caller& caller) const;
  // Calls `write` for each event with seq >= from_seq, in order, until the job has ended and its
  // terminal event was written. Returns early (Ok) when `write` returns false or `stop()` turns
  // true. Blocks its thread: for in-process use; the server streams with Events().
  Status Watch(const std::string& id, const Caller& caller, uint64_t from_seq,
               const std::function<bool(const v1::JobEvent&)>& write,
               const std::function<bool()>& stop) const;
  Status Watch(const std::string& id, uint64_t from_seq,
               const std::function<bool(const v1::JobEvent&)>& write,
               const std::function<bool()>& stop) const;

  // Path, size and SHA-256 of a SUCCEEDED job's result.
  struct ResultRef {
    std::string path;
    int64_t size = 0;
    std::string sha256;
  };
  StatusOr<ResultRef> Result(const std::string& id, const Caller& caller) const;
  StatusOr<ResultRef> Result(const std::string& id) const;

  // Deletes ended jobs older than retain_days (a janitor thread calls it; tests may too).
  void ApplyRetention();

  const JobQueueOptions& options() const { return options_; }
  // Replaces the data dir's path in a message for clients (they never see server paths).
  std::string Scrub(std::string message) const;

 private:
  struct Entry;
  struct SlurmObservation;  // job_queue_slurm.cc
  class Observer;

  JobQueue(JobQueueOptions options, std::unique_ptr<JobStore> store);
  void WorkerLoop();
  void JanitorLoop();
  // The next pending job whose owner is below max_running_per_user, removed from pending_; null
  // when none. Requires mu_.
  std::shared_ptr<Entry> TakeRunnable();
  // A validated job, before it is queued or described.
  struct Admission {
    SimConfig config;
    v1::Job job;  // state QUEUED, owner, counts, estimates, spec hash; no id yet
    int64_t total_steps = 0;
    std::string memory_breakdown;
  };
  // Validates the spec and the options (every bad field at once) and estimates the job.
  StatusOr<Admission> Prepare(const v1::JobSpec& spec, const Caller& caller,
                              const SubmitOptions& options) const;
  struct Throughput {
    double particle_steps_per_second = 0.0;
    int jobs = 0;  // over how many jobs (0: none measured)
  };
  // The caller's earlier job made with this request_id (a submission of it replays that job);
  // null for none or an empty id. Requires mu_.
  const v1::Job* FindReplay(const std::string& request_id, const Caller& caller) const;
  // Mean rate of the newest jobs that ran here, with `threads` threads if any did. Requires mu_.
  Throughput MeasuredThroughput(int threads) const;
  // The entry of `id` if `caller` may see it. Requires mu_.
  StatusOr<std::shared_ptr<Entry>> Find(const std::string& id, const Caller& caller) const;
  // Quotas and the memory limit for a new job of `caller` (`memory_breakdown` names the terms of
  // its estimate in the refusal), with `batch_jobs` / `batch_steps` more counted as queued (a
  // dry run's SubmitOptions::batch_*). Requires mu_.
  Status CheckQuotas(const v1::Job& job, const Caller& caller, const std::string& memory_breakdown,
                     int batch_jobs = 0, double batch_steps = 0.0) const;
  // A job found RUNNING at start: the last server died during it. Counts the crash and requeues
  // it, or fails it at max_crashes.
  void RecoverCrashed(v1::Job& job);
  void RunOne(const std::shared_ptr<Entry>& entry);
  // The job's checkpoint to resume from, else a shared settled bed, else null; says which in the
  // job's events.
  std::unique_ptr<CheckpointReader> StartingPoint(Entry& entry, JobCheckpointer& checkpointer);
  // Appends an event (assigning its seq) and wakes watchers (through notifier_). Requires mu_.
  void PushEvent(Entry& entry, v1::JobEvent event);
  // Moves a job to `state`, persists it and emits the state event. Requires mu_.
  void SetState(Entry& entry, v1::JobState state, const std::string& message);
  std::string ResultPath(const std::string& id) const;
  std::string CheckpointPath(const std::string& id) const;
  // A SUCCEEDED job of this build with this spec hash whose result file exists. Requires mu_.
  const Entry* FindFinishedTwin(const std::string& spec_sha256) const;
  // Gives the new job `twin`'s result (a hard link) and marks it SUCCEEDED; false when the file
  // cannot be linked (the job then runs). Requires mu_.
  bool TakeCachedResult(Entry& entry, const Entry& twin);
  // At start, before any worker: what a killed write left behind (results/*.partial,
  // checkpoints/*.tmp). No file of a complete result or checkpoint has either suffix.
  void RemoveLeftovers() const;
  // The largest job number of a file in results/ or checkpoints/ (0: none).
  int64_t LargestIdOnDisk() const;

  // The Slurm backend (job_queue_slurm.cc). Pending jobs are handed to sbatch (a sweep's as one
  // array) and followed with squeue until they end; the batch job's events file feeds watchers.
  void SlurmLoop();
  void SlurmSubmitPending();
  // Submits one batch job (or array) for `entries` (all of one owner and thread count).
  void SlurmSubmit(const std::vector<std::shared_ptr<Entry>>& entries);
  void SlurmPoll();
  // Reads a batch job's new events, exit code and (once it ended well) its result's SHA-256 into
  // `o`, without mu_.
  void ObserveBatchFiles(SlurmObservation& o) const;
  // Moves the events `o` read into the job's log. Requires mu_.
  void TakeBatchEvents(Entry& entry, SlurmObservation& o);
  // The batch job of `entry` has ended, or Slurm lost it (`o.slurm.state` empty): records the
  // outcome, or queues the job again to resume from its checkpoint. Requires mu_.
  void SlurmFinish(Entry& entry, const SlurmObservation& o);
  void SlurmResubmit(Entry& entry, const std::string& why, bool counts_as_crash);
  std::string SlurmScriptPath() const;

  JobQueueOptions options_;
  // options_.data_dir made absolute once: batch jobs run elsewhere and need full paths.
  std::string data_dir_abs_;
  std::unique_ptr<JobStore> store_;

  mutable std::mutex mu_;
  std::condition_variable work_cv_;
  // By job number, so that iteration is in submission order.
  std::map<int64_t, std::shared_ptr<Entry>> jobs_;
  std::deque<int64_t> pending_;
  bool shutting_down_ = false;
  std::atomic<bool> interrupt_{false};
  std::vector<std::thread> workers_;
  std::thread janitor_;
  std::condition_variable janitor_cv_;
  std::thread slurm_thread_;
  // Runs watchers' wake-ups. Logs push to it only while the queue runs; destroyed first (last
  // member), it delivers what Shutdown's closing of the logs queued, then joins.
  std::unique_ptr<Notifier> notifier_;
};

bool IsTerminal(v1::JobState state);
double UnixNow();

}  // namespace dem
