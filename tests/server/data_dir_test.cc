// What a new user found when trying to break the data dir, each fixed: leftovers of killed writes,
// ghost jobs of a crash inside an insert, ids reused over old results, stale progress after a
// restart, no PHASE_WRITING, an unwritable output found only after the computation.
#include <sqlite3.h>

#include <filesystem>
#include <fstream>

#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

#include "server/job_queue.h"
#include "tests/server/demd_process.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

using std::chrono::seconds;
using testing::OpenQueue;

TEST(DataDir, LeftoversOfKilledWritesAreRemovedAtStart) {
  testing::TempDir dir;
  { auto q = OpenQueue(dir); }
  std::ofstream(dir / "results/j-000007.h5.partial") << "half a result";
  std::ofstream(dir / "results/j-000007.xmf.partial") << "half";
  std::ofstream(dir / "checkpoints/j-000007.h5.tmp") << "half a checkpoint";
  std::ofstream(dir / "results/j-000006.h5") << "a complete result stays";
  auto q = OpenQueue(dir);
  EXPECT_FALSE(std::filesystem::exists(dir / "results/j-000007.h5.partial"));
  EXPECT_FALSE(std::filesystem::exists(dir / "results/j-000007.xmf.partial"));
  EXPECT_FALSE(std::filesystem::exists(dir / "checkpoints/j-000007.h5.tmp"));
  EXPECT_TRUE(std::filesystem::exists(dir / "results/j-000006.h5"));
}

TEST(DataDir, ANewJobsDbNeverReusesTheIdOfAnOldResult) {
  testing::TempDir dir;
  std::filesystem::create_directories(dir / "results");
  std::ofstream(dir / "results/j-000041.h5") << "an old result, its jobs.db lost";
  auto q = OpenQueue(dir);
  auto job = q->Submit(testing::TinySpec());
  ASSERT_TRUE(job.ok());
  EXPECT_EQ(job->id(), "j-000042");
  std::ifstream old(dir / "results/j-000041.h5");
  std::string text;
  std::getline(old, text);
  EXPECT_EQ(text, "an old result, its jobs.db lost");
}

TEST(DataDir, ARowWithoutIdIsNotAGhostJob) {
  testing::TempDir dir;
  { auto q = OpenQueue(dir); }
  // What an older demd left when it crashed between the two statements of an insert.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "jobs.db").c_str(), &db), SQLITE_OK);
  ASSERT_EQ(
      sqlite3_exec(db, "INSERT INTO jobs(state, job) VALUES(1, x'')", nullptr, nullptr, nullptr),
      SQLITE_OK);
  sqlite3_close(db);
  auto q = OpenQueue(dir);
  for (const v1::Job& j : q->List(v1::JOB_STATE_UNSPECIFIED, 0)) EXPECT_FALSE(j.id().empty());
  EXPECT_TRUE(q->List(v1::JOB_STATE_UNSPECIFIED, 0).empty());
  auto job = q->Submit(testing::TinySpec());
  ASSERT_TRUE(job.ok());
  EXPECT_EQ(job->id(), "j-000002") << "the ghost's row number is not handed out again";
}

TEST(DataDir, RequeuedJobsShowNoStaleProgressAndWritingIsReported) {
  testing::TempDir dir;
  std::string id;
  {
    auto q = OpenQueue(dir);
    q->Start();
    id = q->Submit(testing::TinySpec(0.5))->id();
    ASSERT_TRUE(testing::WaitFor([&] { return q->Get(id)->progress().step() > 0; }, seconds(30)));
    q->Shutdown();
    EXPECT_GT(q->Get(id)->progress().step(), 0);
  }
  auto q = OpenQueue(dir);
  EXPECT_EQ(q->Get(id)->state(), v1::JOB_STATE_QUEUED);
  EXPECT_EQ(q->Get(id)->progress().step(), 0) << "no progress of the last attempt shown as current";
  q->Start();
  bool writing = false;
  ASSERT_TRUE(q->Watch(
                   id, 0,
                   [&](const v1::JobEvent& e) {
                     if (e.has_progress() && e.progress().phase() == v1::PHASE_WRITING)
                       writing = true;
                     return true;
                   },
                   [] { return false; })
                  .ok());
  EXPECT_EQ(q->Get(id)->state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_TRUE(writing) << "PHASE_WRITING sent before the result write";
}

TEST(DataDir, AnUnwritableOutputFailsBeforeAnyComputation) {
  testing::TempDir dir;
  std::string json;
  ASSERT_TRUE(google::protobuf::util::MessageToJsonString(testing::TinySpec(5.0), &json).ok());
  std::ofstream(dir / "spec.json") << json;
  const auto t0 = std::chrono::steady_clock::now();
  const CommandResult r = RunCommand(std::string(DEMD_PATH) + " run --spec " + (dir / "spec.json") +
                                     " --out /nonexistent-dir/r.h5 2>&1");
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("cannot write /nonexistent-dir/r.h5"), std::string::npos) << r.out;
  EXPECT_LT(secs, 5.0) << "five revolutions were not computed first";
}

}  // namespace
}  // namespace dem
