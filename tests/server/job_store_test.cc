#include "server/job_store.h"

#include <gtest/gtest.h>

#include "tests/server/test_util.h"

namespace dem {
namespace {

TEST(JobStore, InsertAssignsSequentialIdsAndSurvivesReopen) {
  testing::TempDir dir;
  {
    auto store = JobStore::Open(dir / "jobs.db");
    ASSERT_TRUE(store.ok()) << store.status().message();
    for (int i = 0; i < 3; ++i) {
      v1::Job job;
      *job.mutable_spec() = testing::TinySpec();
      job.mutable_spec()->set_name("job" + std::to_string(i));
      job.set_state(v1::JOB_STATE_QUEUED);
      ASSERT_TRUE((*store)->Insert(&job).ok());
      EXPECT_EQ(job.id(), "j-00000" + std::to_string(i + 1));
    }
    v1::Job done;
    done.set_id("j-000002");
    done.set_state(v1::JOB_STATE_SUCCEEDED);
    done.set_result_sha256("abc");
    ASSERT_TRUE((*store)->Update(done).ok());
    v1::Job missing;
    missing.set_id("j-999999");
    EXPECT_EQ((*store)->Update(missing).code(), StatusCode::kNotFound);
  }
  auto store = JobStore::Open(dir / "jobs.db");
  ASSERT_TRUE(store.ok());
  auto jobs = (*store)->LoadAll();
  ASSERT_TRUE(jobs.ok());
  ASSERT_EQ(jobs->size(), 3u);
  EXPECT_EQ((*jobs)[0].spec().name(), "job0");
  EXPECT_EQ((*jobs)[1].state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ((*jobs)[1].result_sha256(), "abc");
  EXPECT_EQ((*jobs)[2].state(), v1::JOB_STATE_QUEUED);
}

TEST(JobStore, UnwritablePathIsAnError) {
  auto store = JobStore::Open("/proc/definitely/not/here/jobs.db");
  EXPECT_FALSE(store.ok());
}

}  // namespace
}  // namespace dem
