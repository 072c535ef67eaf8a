// Durable record of every job (SQLite in the data dir). The queue keeps the live state in memory
// and writes each job here on every state change, so that after a restart finished jobs are still
// listed and fetchable, and queued or interrupted ones run again.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "common/status.h"
#include "dem/v1/dem.pb.h"

struct sqlite3;

namespace dem {

// The number of an id "j-000017" (17), or -1 when `id` is not of that form. Jobs are ordered by
// it, never by the id's text (j-1000000 comes after j-999999).
int64_t JobNumber(const std::string& id);

class JobStore {
 public:
  static StatusOr<std::unique_ptr<JobStore>> Open(const std::string& path);
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  // Inserts a new job, assigns its id ("j-000001", ...) and stores it.
  Status Insert(v1::Job* job);
  // Replaces the stored record of an existing job.
  Status Update(const v1::Job& job);
  // Removes a job's record (DeleteJob, retention); Ok when there was none.
  Status Delete(const std::string& id);
  // Ids after this store's start at j-(n+1) or later, so that a new jobs.db next to older
  // results never hands out a used id.
  Status ReserveIdsThrough(int64_t n);
  // Every job, oldest first (records without an id, which no client ever saw, are skipped).
  StatusOr<std::vector<v1::Job>> LoadAll();

 private:
  explicit JobStore(sqlite3* db) : db_(db) {}
  Status Exec(const char* sql);
  Status InsertLocked(v1::Job* job);

  std::mutex mu_;
  sqlite3* db_;
  std::string path_;
};

}  // namespace dem
