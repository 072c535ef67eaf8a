#include "server/job_store.h"

#include <sqlite3.h>

#include <cstdio>

namespace dem {
namespace {

std::string FormatId(int64_t rowid) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "j-%06lld", static_cast<long long>(rowid));
  return buf;
}

// Finalizes a prepared statement on every path out of a function.
struct Stmt {
  sqlite3_stmt* s = nullptr;
  ~Stmt() { sqlite3_finalize(s); }
};

// What to do about a damaged store: demd never starts on one (it would drop jobs silently).
Status Damaged(const std::string& path, const std::string& why) {
  return Internal("job store " + path + " is damaged (" + why +
                  "); demd will not start on it. Restore it from a backup, or move it aside to "
                  "start with an empty job list: results/ and checkpoints/ are kept, and new ids "
                  "will not reuse theirs");
}

}  // namespace

int64_t JobNumber(const std::string& id) {
  if (id.size() < 3 || id.size() > 20 || id.compare(0, 2, "j-") != 0) return -1;
  int64_t n = 0;
  for (size_t i = 2; i < id.size(); ++i) {
    if (id[i] < '0' || id[i] > '9') return -1;
    n = n * 10 + (id[i] - '0');
  }
  return n;
}

StatusOr<std::unique_ptr<JobStore>> JobStore::Open(const std::string& path) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return Internal("cannot open job store " + path + ": " + msg);
  }
  std::unique_ptr<JobStore> store(new JobStore(db));
  // WAL keeps readers and the single writer apart; NORMAL sync is durable across process crashes.
  // The WAL is checkpointed every 8 pages and cut back to 32 kB, so that it stays small (progress
  // rewrites a running job's record about once a second) and a file-size limit that a result
  // reaches leaves the store writable.
  for (const char* sql : {"PRAGMA journal_mode=WAL;", "PRAGMA synchronous=NORMAL;",
                          "PRAGMA wal_autocheckpoint=8;", "PRAGMA journal_size_limit=32768;",
                          "CREATE TABLE IF NOT EXISTS jobs ("
                          "  rowid INTEGER PRIMARY KEY AUTOINCREMENT,"
                          "  id TEXT UNIQUE,"
                          "  state INTEGER NOT NULL,"
                          "  job BLOB NOT NULL);"}) {
    Status s = store->Exec(sql);
    if (!s.ok()) return Damaged(path, s.message());
  }
  // A truncated or overwritten file can still open: check every page before trusting it.
  Stmt check;
  sqlite3_prepare_v2(db, "PRAGMA quick_check;", -1, &check.s, nullptr);
  const int rc = sqlite3_step(check.s);
  const char* result =
      rc == SQLITE_ROW ? reinterpret_cast<const char*>(sqlite3_column_text(check.s, 0)) : nullptr;
  if (result == nullptr || std::string(result) != "ok")
    return Damaged(path, result != nullptr ? result : sqlite3_errmsg(db));
  store->path_ = path;
  return store;
}

JobStore::~JobStore() { sqlite3_close(db_); }

Status JobStore::Exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err ? err : "unknown";
    sqlite3_free(err);
    return Internal(std::string("job store: ") + msg);
  }
  return Status::Ok();
}

Status JobStore::Insert(v1::Job* job) {
  std::lock_guard<std::mutex> lock(mu_);
  // One transaction: a crash between the row and its id must not leave a job without an id.
  if (Status s = Exec("BEGIN IMMEDIATE;"); !s.ok()) return s;
  Status s = InsertLocked(job);
  if (Status end = Exec(s.ok() ? "COMMIT;" : "ROLLBACK;"); s.ok() && !end.ok()) return end;
  return s;
}

Status JobStore::InsertLocked(v1::Job* job) {
  {
    Stmt st;
    sqlite3_prepare_v2(db_, "INSERT INTO jobs(state, job) VALUES(?, x'')", -1, &st.s, nullptr);
    sqlite3_bind_int(st.s, 1, job->state());
    if (sqlite3_step(st.s) != SQLITE_DONE)
      return Internal(std::string("job store insert: ") + sqlite3_errmsg(db_));
  }
  job->set_id(FormatId(sqlite3_last_insert_rowid(db_)));
  const std::string blob = job->SerializeAsString();
  Stmt st;
  sqlite3_prepare_v2(db_, "UPDATE jobs SET id = ?, job = ? WHERE rowid = ?", -1, &st.s, nullptr);
  sqlite3_bind_text(st.s, 1, job->id().c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_blob(st.s, 2, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
  sqlite3_bind_int64(st.s, 3, sqlite3_last_insert_rowid(db_));
  if (sqlite3_step(st.s) != SQLITE_DONE)
    return Internal(std::string("job store insert: ") + sqlite3_errmsg(db_));
  return Status::Ok();
}

Status JobStore::Update(const v1::Job& job) {
  std::lock_guard<std::mutex> lock(mu_);
  const std::string blob = job.SerializeAsString();
  Stmt st;
  sqlite3_prepare_v2(db_, "UPDATE jobs SET state = ?, job = ? WHERE id = ?", -1, &st.s, nullptr);
  sqlite3_bind_int(st.s, 1, job.state());
  sqlite3_bind_blob(st.s, 2, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
  sqlite3_bind_text(st.s, 3, job.id().c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(st.s) != SQLITE_DONE)
    return Internal(std::string("job store update: ") + sqlite3_errmsg(db_));
  if (sqlite3_changes(db_) != 1)
    return Status(StatusCode::kNotFound, "job store: no job " + job.id());
  return Status::Ok();
}

Status JobStore::Delete(const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt st;
  sqlite3_prepare_v2(db_, "DELETE FROM jobs WHERE id = ?", -1, &st.s, nullptr);
  sqlite3_bind_text(st.s, 1, id.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(st.s) != SQLITE_DONE)
    return Internal(std::string("job store delete: ") + sqlite3_errmsg(db_));
  return Status::Ok();
}

Status JobStore::ReserveIdsThrough(int64_t n) {
  std::lock_guard<std::mutex> lock(mu_);
  const std::string v = std::to_string(n);
  const std::string sql =
      "INSERT INTO sqlite_sequence(name, seq) SELECT 'jobs', 0 WHERE NOT EXISTS "
      "(SELECT 1 FROM sqlite_sequence WHERE name = 'jobs'); "
      "UPDATE sqlite_sequence SET seq = " +
      v + " WHERE name = 'jobs' AND seq < " + v + ";";
  return Exec(sql.c_str());
}

StatusOr<std::vector<v1::Job>> JobStore::LoadAll() {
  std::lock_guard<std::mutex> lock(mu_);
  Stmt st;
  sqlite3_prepare_v2(db_, "SELECT job FROM jobs ORDER BY rowid", -1, &st.s, nullptr);
  std::vector<v1::Job> jobs;
  int rc;
  while ((rc = sqlite3_step(st.s)) == SQLITE_ROW) {
    v1::Job job;
    const void* data = sqlite3_column_blob(st.s, 0);
    const int size = sqlite3_column_bytes(st.s, 0);
    if (!job.ParseFromArray(data, size)) return Damaged(path_, "a job record does not parse");
    // Records of older servers may hold unknown (possibly deeply nested) fields that clients
    // would choke on: they never leave the store again.
    job.DiscardUnknownFields();
    if (job.id().empty()) continue;  // never acknowledged: older demd crashed inside Insert
    jobs.push_back(std::move(job));
  }
  if (rc != SQLITE_DONE) return Damaged(path_, sqlite3_errmsg(db_));
  return jobs;
}

}  // namespace dem
