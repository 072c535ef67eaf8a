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
};

// The caller of the overloads without one: tests and `demd run`.
const Caller& LocalAdmin();

}  // namespace dem
