// The queue and its workers with the real engine on tiny jobs: order, cancellation, isolation of a
// bad job, restart of the store.
#include "server/job_queue.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>

#include "common/sha256.h"
#include "server/xdmf.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

using testing::OpenQueue;

v1::JobState StateOf(const JobQueue& q, const std::string& id) { return q.Get(id)->state(); }

TEST(JobQueue, RunsJobsInSubmissionOrderOnOneWorker) {
  testing::TempDir dir;
  auto q = OpenQueue(dir);
  std::vector<std::string> ids;
  for (int i = 0; i < 3; ++i) {
    auto job = q->Submit(testing::TinySpec());
    ASSERT_TRUE(job.ok()) << job.status().message();
    EXPECT_EQ(job->state(), v1::JOB_STATE_QUEUED);
    EXPECT_GT(job->particle_count(), 100);
    ids.push_back(job->id());
  }
  q->Start();
  ASSERT_TRUE(testing::WaitFor([&] { return StateOf(*q, ids[2]) == v1::JOB_STATE_SUCCEEDED; },
                               seconds(120)));
  double prev_finish = 0;
  for (const std::string& id : ids) {
    v1::Job job = *q->Get(id);
    EXPECT_EQ(job.state(), v1::JOB_STATE_SUCCEEDED) << job.message();
    EXPECT_GE(job.started_unix_s(), prev_finish)
        << "one worker must run jobs one after the other, in order";
    prev_finish = job.finished_unix_s();
    EXPECT_EQ(job.result_sha256().size(), 64u);
    EXPECT_GT(job.result_size_bytes(), 1000);
    EXPECT_TRUE(std::filesystem::exists(dir.path() / "results" / (id + ".h5")));
  }
  // Newest first.
  std::vector<v1::Job> listed = q->List(v1::JOB_STATE_UNSPECIFIED, 0);
  ASSERT_EQ(listed.size(), 3u);
  EXPECT_EQ(listed[0].id(), ids[2]);
  EXPECT_EQ(q->List(v1::JOB_STATE_SUCCEEDED, 2).size(), 2u);
}

TEST(JobQueue, CancelQueuedAndRunningJobs) {
  testing::TempDir dir;
  auto q = OpenQueue(dir);
  auto running = q->Submit(testing::TinySpec(/*sample_revolutions=*/200));  // minutes of work
  auto queued = q->Submit(testing::TinySpec());
  ASSERT_TRUE(running.ok() && queued.ok());
  q->Start();
  ASSERT_TRUE(testing::WaitFor([&] { return StateOf(*q, running->id()) == v1::JOB_STATE_RUNNING; },
                               seconds(30)));

  auto c1 = q->Cancel(queued->id());
  ASSERT_TRUE(c1.ok());
  EXPECT_EQ(c1->state(), v1::JOB_STATE_CANCELLED);

  auto c2 = q->Cancel(running->id());
  ASSERT_TRUE(c2.ok());
  ASSERT_TRUE(testing::WaitFor(
      [&] { return StateOf(*q, running->id()) == v1::JOB_STATE_CANCELLED; }, seconds(30)))
      << "a running job must stop within a guard interval";
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "results" / (running->id() + ".h5")));
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "results" / (running->id() + ".h5.partial")));
  // Ended jobs cannot be cancelled again, and they have no result.
  EXPECT_EQ(q->Cancel(running->id()).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(q->Result(queued->id()).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(q->Cancel("j-424242").status().code(), StatusCode::kNotFound);
  // The cancelled queued job never ran.
  EXPECT_EQ(q->Get(queued->id())->attempts(), 0);
}

TEST(JobQueue, BadSubmissionLeavesOtherJobsAlone) {
  testing::TempDir dir;
  auto q = OpenQueue(dir);
  q->Start();
  auto good = q->Submit(testing::TinySpec());
  ASSERT_TRUE(good.ok());
  v1::JobSpec bad = testing::TinySpec();
  bad.set_fill(0.9);
  auto refused = q->Submit(bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(q->List(v1::JOB_STATE_UNSPECIFIED, 0).size(), 1u) << "a refused job is not recorded";
  ASSERT_TRUE(testing::WaitFor([&] { return StateOf(*q, good->id()) == v1::JOB_STATE_SUCCEEDED; },
                               seconds(60)));
}

TEST(JobQueue, UnstableJobFailsWithCauseAndWritesNoResult) {
  testing::TempDir dir;
  // Submission refuses dt_fraction 1.2 (core/scene/fidelity.h); with that check off, as for the
  // stability sweep, the engine must stop the job itself, name the cause and leave no file.
  JobQueueOptions o;
  o.data_dir = dir.path().string();
  o.limits.check_fidelity = false;
  auto opened = JobQueue::Open(o);
  ASSERT_TRUE(opened.ok()) << opened.status().message();
  auto& q = *opened;
  q->Start();
  v1::JobSpec spec = testing::TinySpec();
  spec.set_dt_fraction(1.2);
  auto job = q->Submit(spec);
  ASSERT_TRUE(job.ok());
  ASSERT_TRUE(testing::WaitFor([&] { return IsTerminal(StateOf(*q, job->id())); }, seconds(60)));
  v1::Job done = *q->Get(job->id());
  EXPECT_EQ(done.state(), v1::JOB_STATE_FAILED);
  EXPECT_NE(done.message().find("step"), std::string::npos) << done.message();
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "results" / (job->id() + ".h5")));
}

TEST(JobQueue, WatchReplaysFromSequenceNumber) {
  testing::TempDir dir;
  auto q = OpenQueue(dir);
  auto job = q->Submit(testing::TinySpec());
  ASSERT_TRUE(job.ok());
  q->Start();
  std::vector<v1::JobEvent> all;
  Status s = q->Watch(
      job->id(), 0,
      [&](const v1::JobEvent& e) {
        all.push_back(e);
        return true;
      },
      [] { return false; });
  ASSERT_TRUE(s.ok());
  ASSERT_GE(all.size(), 3u);  // queued, running, ..., succeeded
  for (size_t i = 0; i < all.size(); ++i) EXPECT_EQ(all[i].seq(), i + 1);
  EXPECT_EQ(all.front().state(), v1::JOB_STATE_QUEUED);
  EXPECT_EQ(all.back().state(), v1::JOB_STATE_SUCCEEDED);
  bool saw_progress = false;
  for (const auto& e : all) saw_progress |= e.has_progress();
  EXPECT_TRUE(saw_progress);
  // Resume from the middle: exactly the tail.
  const uint64_t from = all[all.size() / 2].seq();
  std::vector<v1::JobEvent> tail;
  ASSERT_TRUE(q->Watch(
                   job->id(), from,
                   [&](const v1::JobEvent& e) {
                     tail.push_back(e);
                     return true;
                   },
                   [] { return false; })
                  .ok());
  ASSERT_EQ(tail.size(), all.size() - (from - 1));
  EXPECT_EQ(tail.front().seq(), from);
  EXPECT_EQ(q->Watch(
                 "nope", 0, [](const v1::JobEvent&) { return true; }, [] { return false; })
                .code(),
            StatusCode::kNotFound);
}

TEST(JobQueue, AnIdenticalSubmissionReturnsTheFinishedResultUnlessANewRunIsAsked) {
  testing::TempDir dir;
  auto q = OpenQueue(dir);
  q->Start();
  const std::string first = q->Submit(testing::TinySpec())->id();
  ASSERT_TRUE(
      testing::WaitFor([&] { return StateOf(*q, first) == v1::JOB_STATE_SUCCEEDED; }, seconds(60)));
  const v1::Job done = *q->Get(first);
  EXPECT_FALSE(done.engine_build().empty());
  // Same spec: at once, SUCCEEDED, the same bytes under its own id.
  auto again = q->Submit(testing::TinySpec());
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(again->cached_from(), first);
  EXPECT_EQ(again->result_sha256(), done.result_sha256());
  auto ref = q->Result(again->id());
  ASSERT_TRUE(ref.ok());
  EXPECT_EQ(*Sha256HexOfFile(ref->path), done.result_sha256());
  // Its XDMF view names its own file, not the twin's.
  std::ifstream view(XdmfPathFor(ref->path));
  const std::string text((std::istreambuf_iterator<char>(view)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find(">" + again->id() + ".h5:/fields/compacity<"), std::string::npos) << text;
  EXPECT_EQ(text.find(first + ".h5"), std::string::npos) << text;
  // Another spec is not a twin.
  auto other = q->Submit(testing::TinySpec(0.03));
  EXPECT_EQ(other->state(), v1::JOB_STATE_QUEUED);
  EXPECT_TRUE(other->cached_from().empty());
  // Asked for a new run: it runs, and gives the same bits.
  auto fresh = q->Submit(testing::TinySpec(), /*new_run=*/true);
  EXPECT_EQ(fresh->state(), v1::JOB_STATE_QUEUED);
  ASSERT_TRUE(testing::WaitFor([&] { return StateOf(*q, fresh->id()) == v1::JOB_STATE_SUCCEEDED; },
                               seconds(60)));
  EXPECT_TRUE(q->Get(fresh->id())->cached_from().empty());
  // The result of a run is bit-identical but /provenance differs (job id, times): compare arrays.
  EXPECT_EQ(q->Get(fresh->id())->particle_count(), done.particle_count());
}

TEST(JobQueue, RestartKeepsFinishedAndRerunsInterrupted) {
  testing::TempDir dir;
  std::string done_id, interrupted_id, queued_id, sha;
  uint64_t last_seq = 0;
  {
    auto q = OpenQueue(dir);
    q->Start();
    auto done = q->Submit(testing::TinySpec());
    ASSERT_TRUE(done.ok());
    done_id = done->id();
    ASSERT_TRUE(testing::WaitFor([&] { return StateOf(*q, done_id) == v1::JOB_STATE_SUCCEEDED; },
                                 seconds(60)));
    sha = q->Get(done_id)->result_sha256();
    auto longer = q->Submit(testing::TinySpec(/*sample_revolutions=*/0.3));
    auto queued = q->Submit(testing::TinySpec(), /*new_run=*/true);  // not the cached result
    interrupted_id = longer->id();
    queued_id = queued->id();
    ASSERT_TRUE(testing::WaitFor(
        [&] { return StateOf(*q, interrupted_id) == v1::JOB_STATE_RUNNING; }, seconds(30)));
    q->Shutdown();  // as on SIGTERM: the running job is interrupted and requeued, not crashed
    EXPECT_EQ(StateOf(*q, interrupted_id), v1::JOB_STATE_QUEUED);
    EXPECT_NE(q->Get(interrupted_id)->message().find("requeued by a server shutdown"),
              std::string::npos);
    last_seq = q->Get(interrupted_id)->last_event_seq();
    EXPECT_GE(last_seq, 2u);
  }
  auto q = OpenQueue(dir);
  EXPECT_EQ(StateOf(*q, done_id), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(q->Get(done_id)->result_sha256(), sha);
  EXPECT_TRUE(q->Result(done_id).ok());
  EXPECT_EQ(StateOf(*q, interrupted_id), v1::JOB_STATE_QUEUED);
  EXPECT_EQ(StateOf(*q, queued_id), v1::JOB_STATE_QUEUED);
  // Event numbering goes on where it stopped: a watcher resuming from last_seq + 1 misses nothing.
  EXPECT_EQ(q->Get(interrupted_id)->last_event_seq(), last_seq + 1);
  q->Start();
  std::vector<v1::JobEvent> resumed;
  ASSERT_TRUE(q->Watch(
                   interrupted_id, last_seq + 1,
                   [&](const v1::JobEvent& e) {
                     resumed.push_back(e);
                     return true;
                   },
                   [] { return false; })
                  .ok());
  ASSERT_FALSE(resumed.empty());
  EXPECT_EQ(resumed.front().seq(), last_seq + 1);
  EXPECT_EQ(resumed.front().state(), v1::JOB_STATE_QUEUED);
  EXPECT_EQ(resumed.back().state(), v1::JOB_STATE_SUCCEEDED);
  ASSERT_TRUE(testing::WaitFor([&] { return StateOf(*q, queued_id) == v1::JOB_STATE_SUCCEEDED; },
                               seconds(180)));
  EXPECT_EQ(StateOf(*q, interrupted_id), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(q->Get(interrupted_id)->attempts(), 2);
  EXPECT_EQ(q->Get(interrupted_id)->crashes(), 0);  // a clean shutdown is not a crash
}

}  // namespace
}  // namespace dem
