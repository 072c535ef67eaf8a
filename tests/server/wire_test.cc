// What one client can do to all others over the wire: malformed and hostile requests, deeply
// nested unknown fields, hundreds of open watch streams, a job that crashes the server at every
// start. Real demd on loopback; raw bytes through grpc::GenericStub where a stub would refuse.
#include <gtest/gtest.h>

#include <future>
#include <random>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include "dem/v1/dem.grpc.pb.h"
#include "tests/server/demd_process.h"

namespace dem {
namespace {

grpc::Status RawCall(grpc::GenericStub& stub, const std::string& method, const std::string& bytes,
                     std::string* reply = nullptr) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  grpc::Slice slice(bytes);
  grpc::ByteBuffer request(&slice, 1), response;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&ctx, "/dem.v1.DemService/" + method, grpc::StubOptions(), &request, &response,
                 [&](grpc::Status s) { done.set_value(s); });
  grpc::Status s = done.get_future().get();
  if (reply != nullptr) {
    std::vector<grpc::Slice> slices;
    reply->clear();
    if (response.Dump(&slices).ok())
      for (const grpc::Slice& p : slices)
        reply->append(reinterpret_cast<const char*>(p.begin()), p.size());
  }
  return s;
}

std::string Varint(uint64_t v) {
  std::string out;
  while (v >= 0x80) {
    out += static_cast<char>((v & 0x7f) | 0x80);
    v >>= 7;
  }
  out += static_cast<char>(v);
  return out;
}

// `depth` levels of an unknown length-delimited field 99 nested in each other.
std::string NestedUnknown(int depth) {
  std::string inner;
  for (int i = 0; i < depth; ++i) inner = Varint((99 << 3) | 2) + Varint(inner.size()) + inner;
  return inner;
}

class WireTest : public ::testing::Test {
 protected:
  void SetUp() override {
    demd_ = std::make_unique<DemdProcess>(dir_ / "data", 1);
    channel_ = grpc::CreateChannel(demd_->address(), grpc::InsecureChannelCredentials());
    stub_ = std::make_unique<grpc::GenericStub>(channel_);
    typed_ = v1::DemService::NewStub(channel_);
  }
  bool Alive() {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    v1::ListJobsRequest req;
    v1::ListJobsResponse resp;
    return typed_->ListJobs(&ctx, req, &resp).ok();
  }

  testing::TempDir dir_;
  std::unique_ptr<DemdProcess> demd_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<grpc::GenericStub> stub_;
  std::unique_ptr<v1::DemService::Stub> typed_;
};

TEST_F(WireTest, TwoHundredMalformedRequestsAreEachRefusedAndTheServerLives) {
  std::mt19937_64 rng(7);
  const char* methods[] = {"SubmitJob", "GetJob", "CancelJob", "DeleteJob"};
  v1::JobSpec good;
  good.set_fill(0.05);
  good.set_rpm(60);
  good.set_d(0.008);
  int refused = 0, invalid = 0;
  for (int i = 0; i < 200; ++i) {
    std::string bytes;
    std::string method = "SubmitJob";
    switch (i % 5) {
      case 0: {  // garbage, to any method
        method = methods[rng() % 4];
        bytes.resize(1 + rng() % 300);
        for (char& c : bytes) c = static_cast<char>(rng());
        break;
      }
      case 1: {  // field 1 of SubmitJobRequest (a message) sent as a varint: wrong wire type
        bytes = Varint((1 << 3) | 0) + Varint(rng() % 1000);
        break;
      }
      case 2: {  // NaN and infinities in every double of the spec
        v1::SubmitJobRequest req;
        *req.mutable_spec() = good;
        const double bad[] = {std::nan(""), HUGE_VAL, -HUGE_VAL, 5e-324, -0.0};
        req.mutable_spec()->set_fill(bad[i % 5]);
        req.mutable_spec()->set_rpm(bad[(i + 1) % 5]);
        req.mutable_spec()->set_restitution(bad[(i + 2) % 5]);
        bytes = req.SerializeAsString();
        break;
      }
      case 3: {  // a 10 MB name
        v1::SubmitJobRequest req;
        *req.mutable_spec() = good;
        req.mutable_spec()->set_name(std::string(10 << 20, 'x'));
        bytes = req.SerializeAsString();
        break;
      }
      case 4: {  // invalid UTF-8 in a string, and a truncated message
        v1::GetJobRequest req;
        req.set_id("j-\xff\xfe");
        bytes = req.SerializeAsString();
        method = "GetJob";
        if (i % 2) {
          v1::SubmitJobRequest sub;
          *sub.mutable_spec() = good;
          bytes = sub.SerializeAsString().substr(0, 7);
          method = "SubmitJob";
        }
        break;
      }
    }
    const grpc::Status s = RawCall(*stub_, method, bytes);
    if (!s.ok()) ++refused;
    if (s.error_code() == grpc::StatusCode::INVALID_ARGUMENT ||
        s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED ||
        s.error_code() == grpc::StatusCode::NOT_FOUND)
      ++invalid;
    EXPECT_NE(s.error_code(), grpc::StatusCode::INTERNAL) << i << ": " << s.error_message();
    EXPECT_NE(s.error_code(), grpc::StatusCode::UNAVAILABLE) << i << ": the server died";
  }
  EXPECT_GE(refused, 190);
  EXPECT_EQ(invalid, refused);
  EXPECT_TRUE(Alive());
  // Malformed protobuf is the client's fault: INVALID_ARGUMENT naming the message type.
  const grpc::Status s = RawCall(*stub_, "SubmitJob", "\x0a\xff\xff\xff");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("dem.v1.SubmitJobRequest"), std::string::npos);
}

TEST_F(WireTest, DeeplyNestedUnknownFieldsAreDroppedAtTheBoundary) {
  v1::SubmitJobRequest req;
  req.mutable_spec()->set_fill(0.05);
  req.mutable_spec()->set_rpm(60);
  req.mutable_spec()->set_d(0.008);
  req.mutable_spec()->set_name("nested");
  req.mutable_spec()->set_settle_time(0.05);
  req.mutable_spec()->set_warmup_revolutions(0);
  req.mutable_spec()->set_sample_revolutions(0.02);
  // Unknown field inside the spec, 95 levels deep (a client's own parser stops at 100).
  std::string spec = req.spec().SerializeAsString() + NestedUnknown(95);
  const std::string bytes = Varint((1 << 3) | 2) + Varint(spec.size()) + spec;
  std::string reply;
  const grpc::Status s = RawCall(*stub_, "SubmitJob", bytes, &reply);
  ASSERT_TRUE(s.ok()) << s.error_message();
  v1::SubmitJobResponse resp;
  ASSERT_TRUE(resp.ParseFromString(reply));
  EXPECT_TRUE(resp.job().spec().GetReflection()->GetUnknownFields(resp.job().spec()).empty());
  // Every client can still list, also after a restart.
  EXPECT_TRUE(Alive());
  demd_.reset();
  demd_ = std::make_unique<DemdProcess>(dir_ / "data", 1);
  channel_ = grpc::CreateChannel(demd_->address(), grpc::InsecureChannelCredentials());
  typed_ = v1::DemService::NewStub(channel_);
  EXPECT_TRUE(Alive());
}

TEST_F(WireTest, HundredsOfOpenWatchStreamsHoldNoThreadEach) {
  const CommandResult sub = Demctl(demd_->address(),
                                   "submit --fill 0.05 --rpm 60 --d 8mm --settle-time 0.05 "
                                   "--warmup-revolutions 0 --sample-revolutions 3 --threads 1");
  ASSERT_EQ(sub.exit_code, 0);
  const std::string id = Trim(sub.out);
  const auto threads = [&] {
    std::ifstream in("/proc/" + std::to_string(demd_->pid()) + "/status");
    std::string line;
    while (std::getline(in, line))
      if (line.rfind("Threads:", 0) == 0) return std::stoi(line.substr(8));
    return -1;
  };
  const int before = threads();
  grpc::CompletionQueue cq;
  constexpr int kWatchers = 300;
  std::vector<std::unique_ptr<grpc::ClientContext>> ctx(kWatchers);
  std::vector<std::unique_ptr<grpc::ClientAsyncReader<v1::JobEvent>>> readers(kWatchers);
  std::vector<v1::JobEvent> events(kWatchers);
  v1::WatchJobRequest req;
  req.set_id(id);
  for (int i = 0; i < kWatchers; ++i) {
    ctx[i] = std::make_unique<grpc::ClientContext>();
    readers[i] = typed_->AsyncWatchJob(ctx[i].get(), req, &cq, reinterpret_cast<void*>(i));
  }
  // Every stream started and delivered its first event.
  std::vector<int> got(kWatchers, 0);
  int first_events = 0;
  while (first_events < kWatchers) {
    void* tag;
    bool ok;
    ASSERT_TRUE(cq.Next(&tag, &ok));
    const int i = static_cast<int>(reinterpret_cast<intptr_t>(tag));
    ASSERT_TRUE(ok);
    if (got[i]++ == 1) ++first_events;
    if (got[i] <= 1) readers[i]->Read(&events[i], tag);
  }
  const int during = threads();
  EXPECT_LT(during - before, 20) << before << " threads before, " << during << " with " << kWatchers
                                 << " open streams";
  // Meanwhile GetJob answers.
  grpc::ClientContext g;
  g.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  v1::GetJobRequest gr;
  gr.set_id(id);
  v1::Job job;
  EXPECT_TRUE(typed_->GetJob(&g, gr, &job).ok());
  for (auto& c : ctx) c->TryCancel();
  cq.Shutdown();
  void* tag;
  bool ok;
  while (cq.Next(&tag, &ok)) {
  }
}

TEST(CrashTest, AJobThatKillsTheServerAtEveryStartIsFailedAfterThreeCrashes) {
  testing::TempDir dir;
  std::string id;
  for (int start = 0; start < 3; ++start) {
    // job-started blocks the worker as a crash would stop it; kill -9 makes it one.
    DemdProcess demd(dir / "data", 1, {}, {"DEMD_FAILPOINT=job-started"});
    if (start == 0) {
      id = Trim(Demctl(demd.address(),
                       "submit --fill 0.05 --rpm 60 --d 8mm --settle-time 0.05 "
                       "--warmup-revolutions 0 --sample-revolutions 0.02")
                    .out);
    }
    // The log is appended to across starts: wait for this start's line.
    const auto reached = [&] {
      const std::string log = demd.Log();
      int n = 0;
      for (size_t at = 0; (at = log.find("failpoint job-started reached", at)) != std::string::npos;
           ++at)
        ++n;
      return n;
    };
    ASSERT_TRUE(testing::WaitFor([&] { return reached() == start + 1; }, std::chrono::seconds(60)))
        << "start " << start;
    demd.Kill();
  }
  DemdProcess demd(dir / "data", 1);
  const CommandResult status = Demctl(demd.address(), "status " + id);
  EXPECT_NE(status.out.find("failed"), std::string::npos) << status.out;
  EXPECT_NE(status.out.find("stopped abnormally during 3"), std::string::npos) << status.out;
  EXPECT_EQ(Demctl(demd.address(), "watch " + id).exit_code, 1);
}

}  // namespace
}  // namespace dem
