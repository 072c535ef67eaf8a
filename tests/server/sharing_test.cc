// One queue, several users: quotas, idempotent submission, delete and retention, paging in
// numeric order, bounded event logs, crash accounting, set-up cancellation. In process, real jobs.
#include <gtest/gtest.h>

#include <filesystem>
#include <thread>

#include "core/scene/scene_builder.h"
#include "server/event_log.h"
#include "server/job_queue.h"
#include "server/spec_validation.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

using std::chrono::seconds;

const Caller kAlice{"alice", false};
const Caller kBob{"bob", false};
const Caller kRoot{"root", true};

// Submit options: a new run whatever ran before, or an idempotency key.
JobQueue::SubmitOptions NewRun() {
  JobQueue::SubmitOptions o;
  o.new_run = true;
  return o;
}
JobQueue::SubmitOptions WithRequestId(const std::string& id) {
  JobQueue::SubmitOptions o;
  o.request_id = id;
  return o;
}

std::unique_ptr<JobQueue> Open(const testing::TempDir& dir, JobQueueOptions o = {}) {
  o.data_dir = dir.path().string();
  auto q = JobQueue::Open(o);
  EXPECT_TRUE(q.ok()) << q.status().message();
  return q.ok() ? std::move(*q) : nullptr;
}

v1::JobState StateOf(const JobQueue& q, const std::string& id) {
  auto j = q.Get(id);
  return j.ok() ? j->state() : v1::JOB_STATE_UNSPECIFIED;
}

TEST(SharingTest, QueuedJobsPerUserAreLimitedAndNameTheLimit) {
  testing::TempDir dir;
  JobQueueOptions o;
  o.quotas.max_queued_per_user = 2;
  auto q = Open(dir, o);  // not started: everything stays queued
  ASSERT_TRUE(q->Submit(testing::TinySpec(), kAlice, {}).ok());
  ASSERT_TRUE(q->Submit(testing::TinySpec(), kAlice, NewRun()).ok());
  auto third = q->Submit(testing::TinySpec(), kAlice, NewRun());
  ASSERT_FALSE(third.ok());
  EXPECT_EQ(third.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(third.status().message().find("--max-queued-per-user 2"), std::string::npos)
      << third.status().message();
  EXPECT_TRUE(q->Submit(testing::TinySpec(), kBob, {}).ok()) << "other users are not affected";
}

TEST(SharingTest, WorkPerJobAndPerDayAndMemoryAreBoundedAtSubmission) {
  testing::TempDir dir;
  JobQueueOptions o;
  auto probe = Open(dir, o);
  auto first = probe->Submit(testing::TinySpec(), kAlice, {});
  ASSERT_TRUE(first.ok());
  const int64_t steps = first->estimated_particle_steps();
  EXPECT_GT(steps, first->particle_count() * 1000);  // 0.05 s settling alone is 25,000 steps
  EXPECT_GT(first->memory_estimate_bytes(), 0);
  probe.reset();

  testing::TempDir d2;
  o.quotas.max_job_particle_steps = static_cast<double>(steps) / 2;
  auto q = Open(d2, o);
  auto big = q->Submit(testing::TinySpec(), kAlice, {});
  ASSERT_FALSE(big.ok());
  EXPECT_EQ(big.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(big.status().message().find("--max-job-particle-steps"), std::string::npos);

  testing::TempDir d3;
  o.quotas.max_job_particle_steps = 0;
  o.quotas.max_user_particle_steps_per_day = 2.5 * static_cast<double>(steps);
  q = Open(d3, o);
  EXPECT_TRUE(q->Submit(testing::TinySpec(), kAlice, {}).ok());
  EXPECT_TRUE(q->Submit(testing::TinySpec(), kAlice, NewRun()).ok());
  auto day = q->Submit(testing::TinySpec(), kAlice, NewRun());
  ASSERT_FALSE(day.ok());
  EXPECT_NE(day.status().message().find("--max-user-particle-steps-per-day"), std::string::npos);
  EXPECT_TRUE(q->Submit(testing::TinySpec(), kBob, {}).ok());

  testing::TempDir d4;
  o.quotas.max_user_particle_steps_per_day = 0;
  o.max_job_memory_bytes = 1000;
  q = Open(d4, o);
  auto mem = q->Submit(testing::TinySpec(), kAlice, {});
  ASSERT_FALSE(mem.ok());
  EXPECT_NE(mem.status().message().find("--max-job-memory"), std::string::npos);
}

TEST(SharingTest, AHugeGridIsRefusedAtSubmissionByItsMemoryEstimate) {
  // Every field in range, but 0.5 m / 0.25 mm = 2000 cells per axis: 8e9 cells, hundreds of GB.
  testing::TempDir dir;
  JobQueueOptions o;
  o.max_job_memory_bytes = 16.0 * (1ull << 30);
  auto q = Open(dir, o);
  v1::JobSpec spec = testing::TinySpec();
  spec.set_tumbler_diameter(0.5);
  spec.set_d(0.0005);
  spec.set_fill(1e-4);
  spec.mutable_outputs()->set_grid_cell(0.00025);
  auto job = q->Submit(spec, kAlice, {});
  ASSERT_FALSE(job.ok());
  EXPECT_EQ(job.status().code(), StatusCode::kResourceExhausted) << job.status().message();
  EXPECT_NE(job.status().message().find("GiB"), std::string::npos) << job.status().message();
}

TEST(SharingTest, RunningJobsPerUserLetOtherUsersThrough) {
  testing::TempDir dir;
  JobQueueOptions o;
  o.workers = 2;
  o.quotas.max_running_per_user = 1;
  auto q = Open(dir, o);
  auto a1 = q->Submit(testing::TinySpec(0.3), kAlice, {});
  auto a2 = q->Submit(testing::TinySpec(0.3), kAlice, NewRun());
  auto b1 = q->Submit(testing::TinySpec(0.3), kBob, {});
  ASSERT_TRUE(a1.ok() && a2.ok() && b1.ok());
  q->Start();
  ASSERT_TRUE(testing::WaitFor(
      [&] {
        return StateOf(*q, a1->id()) == v1::JOB_STATE_RUNNING &&
               StateOf(*q, b1->id()) == v1::JOB_STATE_RUNNING;
      },
      seconds(60)));
  EXPECT_EQ(StateOf(*q, a2->id()), v1::JOB_STATE_QUEUED) << "alice's second waits, bob's runs";
  ASSERT_TRUE(testing::WaitFor([&] { return StateOf(*q, a2->id()) == v1::JOB_STATE_SUCCEEDED; },
                               seconds(180)));
}

TEST(SharingTest, ARetriedSubmissionReturnsTheSameJob) {
  testing::TempDir dir;
  auto q = Open(dir);
  auto a = q->Submit(testing::TinySpec(), kAlice, WithRequestId("req-1"));
  auto again = q->Submit(testing::TinySpec(), kAlice, WithRequestId("req-1"));
  auto other = q->Submit(testing::TinySpec(), kBob, WithRequestId("req-1"));
  ASSERT_TRUE(a.ok() && again.ok() && other.ok());
  EXPECT_EQ(a->id(), again->id());
  EXPECT_NE(a->id(), other->id()) << "request ids are per user";
  EXPECT_EQ(q->List(v1::JOB_STATE_UNSPECIFIED, 0).size(), 2u);
  // Also after a restart (the request id is stored with the job).
  q.reset();
  q = Open(dir);
  auto after = q->Submit(testing::TinySpec(), kAlice, WithRequestId("req-1"));
  ASSERT_TRUE(after.ok());
  EXPECT_EQ(after->id(), a->id());
  EXPECT_FALSE(q->Submit(testing::TinySpec(), kAlice, WithRequestId("bad id\n")).ok());
}

TEST(SharingTest, DeleteRemovesRecordResultAndIsOwnerOnly) {
  testing::TempDir dir;
  auto q = Open(dir);
  q->Start();
  auto job = q->Submit(testing::TinySpec(), kAlice, {});
  ASSERT_TRUE(job.ok());
  const std::string id = job->id();
  auto running = q->Delete(id, kAlice);
  if (!running.ok()) {
    EXPECT_EQ(running.status().code(), StatusCode::kFailedPrecondition);
  }
  ASSERT_TRUE(
      testing::WaitFor([&] { return StateOf(*q, id) == v1::JOB_STATE_SUCCEEDED; }, seconds(60)));
  const std::string result = dir / ("results/" + id + ".h5");
  ASSERT_TRUE(std::filesystem::exists(result));
  EXPECT_EQ(q->Delete(id, kBob).status().code(), StatusCode::kNotFound);
  auto freed = q->Delete(id, kAlice);
  ASSERT_TRUE(freed.ok()) << freed.status().message();
  EXPECT_GT(*freed, 10000);
  EXPECT_FALSE(std::filesystem::exists(result));
  EXPECT_EQ(q->Get(id, kAlice).status().code(), StatusCode::kNotFound);
  q.reset();
  q = Open(dir);
  EXPECT_EQ(q->Get(id).status().code(), StatusCode::kNotFound) << "gone from the store too";
}

TEST(SharingTest, RetentionDeletesEndedJobsAfterTheirTime) {
  testing::TempDir dir;
  JobQueueOptions o;
  o.retain_days = 1.0 / 86400.0;  // one second
  auto q = Open(dir, o);
  q->Start();
  auto job = q->Submit(testing::TinySpec(), kAlice, {});
  ASSERT_TRUE(job.ok());
  ASSERT_TRUE(testing::WaitFor(
      [&] { return q->Get(job->id()).status().code() == StatusCode::kNotFound; }, seconds(90)));
  EXPECT_FALSE(std::filesystem::exists(dir / ("results/" + job->id() + ".h5")));
}

TEST(SharingTest, PagesFollowTheNumericOrderOfIds) {
  testing::TempDir dir;
  {
    auto store = JobStore::Open(dir / "jobs.db");
    ASSERT_TRUE(store.ok());
    ASSERT_TRUE((*store)->ReserveIdsThrough(999998).ok());
  }
  auto q = Open(dir);
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(q->Submit(testing::TinySpec(), kAlice, NewRun())->id());
  EXPECT_EQ(ids[0], "j-999999");
  EXPECT_EQ(ids[1], "j-1000000");
  v1::ListJobsRequest req;
  req.set_limit(2);
  std::vector<std::string> seen;
  for (int page = 0; page < 10; ++page) {
    auto p = q->List(req, kAlice);
    ASSERT_TRUE(p.ok());
    for (const v1::Job& j : p->jobs) seen.push_back(j.id());
    // A job submitted between pages never shifts the later pages.
    if (page == 0) {
      ASSERT_TRUE(q->Submit(testing::TinySpec(), kAlice, NewRun()).ok());
    }
    if (p->next_page_token.empty()) break;
    req.set_page_token(p->next_page_token);
  }
  EXPECT_EQ(seen, (std::vector<std::string>{ids[4], ids[3], ids[2], ids[1], ids[0]}));
  req.set_page_token("garbage");
  EXPECT_EQ(q->List(req, kAlice).status().code(), StatusCode::kInvalidArgument);
  req.clear_page_token();
  EXPECT_TRUE(q->List(req, kBob)->jobs.empty());
  EXPECT_EQ(q->List(req, kRoot)->jobs.size(), 2u);
}

TEST(SharingTest, TheSetUpPollsCancellationAndStopsWhenAsked) {
  // A rough wall of about 1.5 million particles: seconds of set-up. Its placement and wall
  // generation poll `stop` many times (not once at the end), and stop at the poll that says so.
  v1::JobSpec spec = testing::TinySpec();
  spec.set_roughness(0.00025);
  spec.set_tumbler_diameter(0.16);
  auto config = SpecToConfig(spec, ServerLimits{});
  ASSERT_TRUE(config.ok()) << config.status().message();
  int polls = 0;
  ASSERT_TRUE(BuildScene(*config, 1, [&] { return ++polls < 0; }).ok());
  EXPECT_GE(polls, 20) << "polled throughout the set-up";
  int asked = 0;
  auto stopped = BuildScene(*config, 1, [&] { return ++asked >= polls / 2; });
  ASSERT_FALSE(stopped.ok());
  EXPECT_EQ(stopped.status().code(), StatusCode::kCancelled);
  EXPECT_LE(asked, polls / 2 + 3) << "returned at (or just after) the poll that asked";

  // Through the queue: a cancel during the set-up ends the job CANCELLED.
  testing::TempDir dir;
  auto q = Open(dir);
  q->Start();
  auto job = q->Submit(spec, kAlice, {});
  ASSERT_TRUE(job.ok()) << job.status().message();
  ASSERT_TRUE(testing::WaitFor([&] { return StateOf(*q, job->id()) == v1::JOB_STATE_RUNNING; },
                               seconds(30)));
  ASSERT_TRUE(q->Cancel(job->id(), kAlice).ok());
  ASSERT_TRUE(testing::WaitFor([&] { return StateOf(*q, job->id()) == v1::JOB_STATE_CANCELLED; },
                               seconds(120)));
}

TEST(EventLogTest, KeepsFewFramesAndFewEventsOnceEnded) {
  EventLogLimits limits;
  limits.max_events = 50;
  limits.max_frames = 4;
  limits.ended_events = 6;
  auto log = std::make_shared<EventLog>(limits, 1);
  for (int i = 0; i < 200; ++i) {
    v1::JobEvent e;
    if (i % 3 == 0) {
      e.mutable_frame()->mutable_slice_compacity()->Resize(1000, 0.5f);
    } else {
      e.mutable_progress()->set_step(i);
    }
    log->Push(std::move(e));
  }
  auto all = log->Read(1, 1000);
  EXPECT_LE(all.size(), 50u);
  int frames = 0;
  for (const auto& e : all) frames += e->has_frame();
  EXPECT_EQ(frames, 4);
  EXPECT_EQ(all.back()->seq(), 200u);
  v1::JobEvent done;
  done.set_state(v1::JOB_STATE_SUCCEEDED);
  log->Push(done);
  all = log->Read(1, 1000);
  ASSERT_EQ(all.size(), 6u);
  frames = 0;
  for (const auto& e : all) frames += e->has_frame();
  EXPECT_EQ(frames, 1) << "the final frame is kept";
  EXPECT_EQ(all.back()->state(), v1::JOB_STATE_SUCCEEDED);
  for (size_t i = 1; i < all.size(); ++i) EXPECT_LT(all[i - 1]->seq(), all[i]->seq());
  // Past the end: how it ended.
  auto tail = log->Read(500, 10);
  ASSERT_EQ(tail.size(), 1u);
  EXPECT_EQ(tail[0]->state(), v1::JOB_STATE_SUCCEEDED);
}

TEST(EventLogTest, SubscribersAreWokenOnceByTheNotifier) {
  Notifier notifier;
  auto log = std::make_shared<EventLog>(EventLogLimits{}, 1, &notifier);
  std::atomic<int> woken{0};
  EXPECT_NE(log->Subscribe(1, [&] { ++woken; }), 0u);
  EXPECT_EQ(woken.load(), 0);
  log->Push(v1::JobEvent());
  ASSERT_TRUE(testing::WaitFor([&] { return woken.load() == 1; }, seconds(5)));
  log->Push(v1::JobEvent());
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(woken.load(), 1) << "one-shot";
  EXPECT_EQ(log->Subscribe(1, [&] { ++woken; }), 0u) << "already available: read again";
  const uint64_t h = log->Subscribe(10, [&] { ++woken; });
  log->Unsubscribe(h);
  for (int i = 0; i < 10; ++i) log->Push(v1::JobEvent());
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(woken.load(), 1);
}

}  // namespace
}  // namespace dem
