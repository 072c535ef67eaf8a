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

// Streams `f` whole; the status, and the bytes with the size and SHA-256 the chunks announced.
Status FetchAll(DemServiceHandler& handler, const v1::FetchResultRequest& f, std::string* bytes,
                std::string* sha, int64_t* total) {
  return handler.FetchResult(kMe, f, [&](const v1::ResultChunk& c) {
    *bytes += c.data();
    *sha = c.sha256();
    *total = c.total_size();
    return true;
  });
}

// Submits `spec` as kMe and waits until it has ended; its id.
std::string RunToEnd(DemServiceHandler& handler, JobQueue& queue, const v1::JobSpec& spec) {
  v1::SubmitJobRequest req;
  *req.mutable_spec() = spec;
  v1::SubmitJobResponse resp;
  EXPECT_TRUE(handler.SubmitJob(kMe, req, &resp).ok());
  const std::string id = resp.job().id();
  EXPECT_TRUE(testing::WaitFor([&] { return queue.Get(id)->state() == v1::JOB_STATE_SUCCEEDED; },
                               std::chrono::seconds(60)));
  return id;
}

TEST_F(HandlerTest, FetchTheXdmfViewNamingTheClientsFile) {
  const std::string id = RunToEnd(*handler_, *queue_, testing::TinySpec());
  v1::FetchResultRequest f;
  f.set_id(id);
  f.set_xdmf_for("my run.h5");
  std::string view, sha;
  int64_t total = -1;
  ASSERT_TRUE(FetchAll(*handler_, f, &view, &sha, &total).ok());
  EXPECT_EQ(static_cast<int64_t>(view.size()), total);
  EXPECT_EQ(Sha256::Hex(view), sha);
  EXPECT_NE(view.find(">my run.h5:/particles/position<"), std::string::npos) << view;
  EXPECT_EQ(view.find(id + ".h5"), std::string::npos) << view;
  // From an offset: the rest of the same text.
  f.set_offset(total - 7);
  std::string rest;
  ASSERT_TRUE(FetchAll(*handler_, f, &rest, &sha, &total).ok());
  EXPECT_EQ(rest, view.substr(view.size() - 7));

  // Not a base name: refused by name before anything is read.
  f.set_offset(0);
  for (const std::string& bad :
       {std::string("a/b.h5"), std::string("x:y.h5"), std::string(".."), std::string(256, 'a'),
        std::string("tab\there"), std::string("c1\xC2\x85.h5")}) {
    f.set_xdmf_for(bad);
    const Status s = handler_->FetchResult(kMe, f, [](const v1::ResultChunk&) { return true; });
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_EQ(s.message().rfind("xdmf_for ", 0), 0u) << s.message();
  }
  f.set_xdmf_for(std::string(251, 'a') + ".h5");  // 254 bytes, UTF-8 allowed
  EXPECT_TRUE(handler_->FetchResult(kMe, f, [](const v1::ResultChunk&) { return true; }).ok());
  f.set_xdmf_for("b\xC3\xA9ton.h5");
  EXPECT_TRUE(handler_->FetchResult(kMe, f, [](const v1::ResultChunk&) { return true; }).ok());

  // A job with neither fields nor particles has no view.
  v1::JobSpec bare = testing::TinySpec();
  bare.mutable_outputs()->set_mean_fields(false);
  bare.mutable_outputs()->set_final_particles(false);
  f.set_id(RunToEnd(*handler_, *queue_, bare));
  const Status none = handler_->FetchResult(kMe, f, [](const v1::ResultChunk&) { return true; });
  EXPECT_EQ(none.code(), StatusCode::kNotFound);
  EXPECT_NE(none.message().find("no XDMF view"), std::string::npos) << none.message();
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
