// What the job queue keeps per job, shared by its files (job_queue.cc runs jobs, job_admission.cc
// admits them). Not for use outside JobQueue.
#pragma once

#include <atomic>
#include <memory>

#include "core/scene/sim_config.h"
#include "dem/v1/dem.pb.h"
#include "server/auth.h"
#include "server/event_log.h"
#include "server/job_queue.h"

namespace dem {

struct JobQueue::Entry {
  v1::Job job;
  SimConfig config;
  std::shared_ptr<EventLog> log;
  std::atomic<bool> cancel_requested{false};
  // Set under mu_ once Delete has taken the job: its files go before the record leaves the map,
  // so a caller who sees NOT_FOUND never finds the files still there.
  bool deleting = false;
  // Slurm backend: bytes of the batch job's events file read so far, whether scancel was sent,
  // polls since squeue last listed the batch job, the step of the last resubmission and how many
  // resubmissions in a row made no progress.
  int64_t events_offset = 0;
  bool scancel_sent = false;
  int missing_polls = 0;
  int64_t resubmitted_at_step = -1;
  int stalled_resubmits = 0;
};

// The caller of the overloads without one: tests and `demd run`.
const Caller& LocalAdmin();

}  // namespace dem
