// The handler without a network: what the gRPC adapter forwards, checked on plain messages.
#include "server/dem_service.h"
#include "server/grpc_service.h"

#include <gtest/gtest.h>

#include "common/sha256.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

const Caller kMe{"alice", false};

class HandlerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    queue_ = testing::OpenQueue(dir_);
    ASSERT_NE(queue_, nullptr);
    queue_->Start();
    handler_ = std::make_unique<DemServiceHandler>(queue_.get());
  }
  testing::TempDir dir_;
  std::unique_ptr<JobQueue> queue_;
  std::unique_ptr<DemServiceHandler> handler_;
};

TEST_F(HandlerTest, FetchStreamsTheWholeFileInChunksWithItsChecksum) {
  v1::SubmitJobRequest req;
  *req.mutable_spec() = testing::TinySpec();
  v1::SubmitJobResponse resp;
  ASSERT_TRUE(handler_->SubmitJob(kMe, req, &resp).ok());
  const std::string id = resp.job().id();

  v1::FetchResultRequest early;
  early.set_id(id);
  v1::JobEvent last;
  v1::WatchJobRequest w;
  w.set_id(id);
  ASSERT_TRUE(handler_
                  ->WatchJob(
                      kMe, w,
                      [&](const v1::JobEvent& e) {
                        last = e;
                        return true;
                      },
                      [] { return false; })
                  .ok());
  ASSERT_EQ(last.state(), v1::JOB_STATE_SUCCEEDED) << last.message();

  std::string bytes, sha;
  int64_t total = -1;
  int chunks = 0;
  v1::FetchResultRequest f;
  f.set_id(id);
  ASSERT_TRUE(handler_
                  ->FetchResult(kMe, f,
                                [&](const v1::ResultChunk& c) {
                                  EXPECT_EQ(c.offset(), static_cast<int64_t>(bytes.size()));
                                  EXPECT_LE(c.data().size(), DemServiceHandler::kChunkBytes);
                                  bytes += c.data();
                                  sha = c.sha256();
                                  total = c.total_size();
                                  ++chunks;
                                  return true;
                                })
                  .ok());
  EXPECT_GE(chunks, 1);
  EXPECT_EQ(static_cast<int64_t>(bytes.size()), total);
  EXPECT_EQ(Sha256::Hex(bytes), sha);
  EXPECT_EQ(bytes.substr(1, 3), "HDF");

  // Resume from an offset: the rest only.
  f.set_offset(total - 10);
  std::string rest;
  ASSERT_TRUE(handler_
                  ->FetchResult(kMe, f,
                                [&](const v1::ResultChunk& c) {
                                  rest += c.data();
                                  return true;
                                })
                  .ok());
  EXPECT_EQ(rest, bytes.substr(total - 10));
  f.set_offset(total + 1);
  Status bad = handler_->FetchResult(kMe, f, [](const v1::ResultChunk&) { return true; });
  EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("offset"), std::string::npos);
}

TEST_F(HandlerTest, ErrorsMapToGrpcCodes) {
  v1::Job job;
  v1::GetJobRequest g;
  g.set_id("j-missing");
  Status s = handler_->GetJob(kMe, g, &job);
  EXPECT_EQ(ToGrpcStatus(s).error_code(), grpc::StatusCode::NOT_FOUND);
  v1::SubmitJobRequest req;
  *req.mutable_spec() = testing::TinySpec();
  req.mutable_spec()->set_rpm(-3);
  v1::SubmitJobResponse resp;
  grpc::Status gs = ToGrpcStatus(handler_->SubmitJob(kMe, req, &resp));
  EXPECT_EQ(gs.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(gs.error_message().find("rpm"), std::string::npos);
  v1::ListJobsRequest l;
  l.set_limit(-1);
  v1::ListJobsResponse lr;
  EXPECT_EQ(handler_->ListJobs(kMe, l, &lr).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace dem
