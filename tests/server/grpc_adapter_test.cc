// The gRPC adapter on a real loopback server inside the test process: status codes and messages as
// a script would see them, including inputs demctl refuses before sending (NaN, infinity).
#include <limits>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "server/dem_service.h"
#include "server/grpc_service.h"
#include "tests/server/test_util.h"

namespace dem {
namespace {

class GrpcAdapterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    queue_ = testing::OpenQueue(dir_);
    ASSERT_NE(queue_, nullptr);
    handler_ = std::make_unique<DemServiceHandler>(queue_.get());
    auth_ = std::move(*Authenticator::Open(""));
    service_ = std::make_unique<GrpcDemService>(handler_.get(), auth_.get());
    grpc::ServerBuilder builder;
    int port = 0;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    builder.RegisterService(service_.get());
    server_ = builder.BuildAndStart();
    ASSERT_GT(port, 0);
    stub_ = v1::DemService::NewStub(grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                                        grpc::InsecureChannelCredentials()));
    queue_->Start();
  }
  void TearDown() override {
    queue_->Shutdown();
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
  }
  grpc::Status Submit(const v1::JobSpec& spec, v1::SubmitJobResponse* resp) {
    grpc::ClientContext ctx;
    v1::SubmitJobRequest req;
    *req.mutable_spec() = spec;
    return stub_->SubmitJob(&ctx, req, resp);
  }

  testing::TempDir dir_;
  std::unique_ptr<JobQueue> queue_;
  std::unique_ptr<DemServiceHandler> handler_;
  std::unique_ptr<Authenticator> auth_;
  std::unique_ptr<GrpcDemService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::DemService::Stub> stub_;
};

TEST_F(GrpcAdapterTest, NonFiniteInputIsInvalidArgumentWhileOtherJobsRun) {
  v1::SubmitJobResponse good;
  ASSERT_TRUE(Submit(testing::TinySpec(0.05), &good).ok());

  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    void (*set)(v1::JobSpec*, double);
    double value;
    const char* field;
  };
  const Case cases[] = {
      {[](v1::JobSpec* s, double v) { s->set_fill(v); }, nan, "fill"},
      {[](v1::JobSpec* s, double v) { s->set_d(v); }, inf, "d "},
      {[](v1::JobSpec* s, double v) { s->set_rpm(v); }, -inf, "rpm"},
      {[](v1::JobSpec* s, double v) { s->set_roughness(v); }, nan, "roughness"},
      {[](v1::JobSpec* s, double v) { s->set_collision_time(v); }, inf, "collision_time"},
  };
  for (const Case& c : cases) {
    v1::JobSpec spec = testing::TinySpec();
    c.set(&spec, c.value);
    v1::SubmitJobResponse resp;
    grpc::Status s = Submit(spec, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << c.field;
    EXPECT_NE(s.error_message().find(c.field), std::string::npos) << s.error_message();
    EXPECT_NE(s.error_message().find("finite"), std::string::npos) << s.error_message();
  }

  // The good job was not disturbed: watch it to the end over the same channel.
  grpc::ClientContext ctx;
  v1::WatchJobRequest w;
  w.set_id(good.job().id());
  auto reader = stub_->WatchJob(&ctx, w);
  v1::JobEvent ev, last;
  uint64_t prev = 0;
  while (reader->Read(&ev)) {
    EXPECT_EQ(ev.seq(), prev + 1);
    prev = ev.seq();
    last = ev;
  }
  ASSERT_TRUE(reader->Finish().ok());
  EXPECT_EQ(last.state(), v1::JOB_STATE_SUCCEEDED) << last.message();

  grpc::ClientContext lctx;
  v1::ListJobsResponse list;
  ASSERT_TRUE(stub_->ListJobs(&lctx, v1::ListJobsRequest(), &list).ok());
  EXPECT_EQ(list.jobs_size(), 1) << "refused jobs are not recorded";
}

TEST_F(GrpcAdapterTest, FetchOfUnfinishedJobIsFailedPrecondition) {
  v1::SubmitJobResponse job;
  ASSERT_TRUE(Submit(testing::TinySpec(100), &job).ok());
  grpc::ClientContext ctx;
  v1::FetchResultRequest f;
  f.set_id(job.job().id());
  auto reader = stub_->FetchResult(&ctx, f);
  v1::ResultChunk chunk;
  EXPECT_FALSE(reader->Read(&chunk));
  grpc::Status s = reader->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(s.error_message().find("has no result"), std::string::npos) << s.error_message();
  grpc::ClientContext cctx;
  v1::CancelJobRequest c;
  c.set_id(job.job().id());
  v1::Job cancelled;
  EXPECT_TRUE(stub_->CancelJob(&cctx, c, &cancelled).ok());
}

}  // namespace
}  // namespace dem
