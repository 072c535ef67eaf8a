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
#include "server/checkpoint_file.h"
#include "server/job_checkpointer.h"
#include "server/job_store.h"
#include "server/spec_validation.h"

namespace dem {

struct JobQueueOptions {
  std::string data_dir;
  int workers = 1;
  ServerLimits limits;  // hardware_threads is the per-job share of the cores
  size_t max_events_per_job = 4096;
  // Wall time between checkpoints of a running job (DATA_DIR/checkpoints/ID.h5); each phase
  // change and a shutdown also write one.
  double checkpoint_interval_s = 600.0;
  // Settled beds shared between jobs that differ only in rpm, warm-up or window
  // (DATA_DIR/beds/<SettledBedKey>.h5): such a job skips settling, bit-identically.
  bool share_settled_beds = true;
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

  // `new_run`: run even when an identical job already succeeded on this build (else that job's
  // result is returned at once, as a new SUCCEEDED job marked cached_from).
  StatusOr<v1::Job> Submit(const v1::JobSpec& spec, bool new_run = false);
  StatusOr<v1::Job> Get(const std::string& id) const;
  // Newest first; `state` UNSPECIFIED lists all; `limit` <= 0 means 1000.
  std::vector<v1::Job> List(v1::JobState state, int limit) const;
  StatusOr<v1::Job> Cancel(const std::string& id);

  // Calls `write` for each event with seq >= from_seq, in order, until the job has ended and its
  // terminal event was written. Returns early (Ok) when `write` returns false or `stop()` turns
  // true.
  Status Watch(const std::string& id, uint64_t from_seq,
               const std::function<bool(const v1::JobEvent&)>& write,
               const std::function<bool()>& stop) const;

  // Path, size and SHA-256 of a SUCCEEDED job's result.
  struct ResultRef {
    std::string path;
    int64_t size = 0;
    std::string sha256;
  };
  StatusOr<ResultRef> Result(const std::string& id) const;

  const JobQueueOptions& options() const { return options_; }

 private:
  struct Entry;
  class Observer;

  JobQueue(JobQueueOptions options, std::unique_ptr<JobStore> store);
  void WorkerLoop();
  void RunOne(const std::shared_ptr<Entry>& entry);
  // The job's checkpoint to resume from, else a shared settled bed, else null; says which in the
  // job's events.
  std::unique_ptr<CheckpointReader> StartingPoint(Entry& entry, JobCheckpointer& checkpointer);
  // Appends an event (assigning its seq) and wakes watchers. Requires mu_.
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

  JobQueueOptions options_;
  std::unique_ptr<JobStore> store_;

  mutable std::mutex mu_;
  std::condition_variable work_cv_;
  mutable std::condition_variable event_cv_;
  std::map<std::string, std::shared_ptr<Entry>> jobs_;
  std::deque<std::string> pending_;
  bool shutting_down_ = false;
  std::atomic<bool> interrupt_{false};
  std::vector<std::thread> workers_;
};

bool IsTerminal(v1::JobState state);
double UnixNow();

}  // namespace dem
