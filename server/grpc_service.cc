#include "server/grpc_service.h"

#include <google/protobuf/io/coded_stream.h>
#include <spdlog/spdlog.h>

#include <mutex>

#include "google/rpc/error_details.pb.h"
#include "google/rpc/status.pb.h"

namespace dem {
namespace {

std::atomic<int> g_open_watches{0};

grpc::Status Refuse(grpc::StatusCode code, std::string message) { return {code, message}; }

// INVALID_ARGUMENT with every field violation as a google.rpc.BadRequest in the status details,
// which gRPC sends as the grpc-status-details-bin trailer.
grpc::Status WithBadRequest(const Status& s) {
  google::rpc::BadRequest bad;
  for (const FieldViolation& v : s.violations()) {
    google::rpc::BadRequest::FieldViolation* f = bad.add_field_violations();
    f->set_field(v.field);
    f->set_description(v.description);
  }
  google::rpc::Status details;
  details.set_code(grpc::StatusCode::INVALID_ARGUMENT);
  details.set_message(s.message());
  details.add_details()->PackFrom(bad);
  return {grpc::StatusCode::INVALID_ARGUMENT, s.message(), details.SerializeAsString()};
}

std::string Flatten(const grpc::ByteBuffer& bytes) {
  std::vector<grpc::Slice> slices;
  std::string out;
  if (!bytes.Dump(&slices).ok()) return out;
  out.reserve(bytes.Length());
  for (const grpc::Slice& s : slices)
    out.append(reinterpret_cast<const char*>(s.begin()), s.size());
  return out;
}

grpc::ByteBuffer Serialize(const google::protobuf::Message& m) {
  const std::string bytes = m.SerializeAsString();
  grpc::Slice slice(bytes);
  return grpc::ByteBuffer(&slice, 1);
}

StatusOr<Caller> Authenticate(const Authenticator& auth, grpc::CallbackServerContext* ctx) {
  const auto& md = ctx->client_metadata();
  auto it = md.find("authorization");
  std::string_view value;
  if (it != md.end()) value = std::string_view(it->second.data(), it->second.size());
  return auth.Authenticate(value);
}

// Streams a job's events: writes one event at a time, and between events waits as a subscription
// on the job's EventLog (woken on the notifier's thread), so an idle stream holds no thread.
class WatchReactor final : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  WatchReactor(std::shared_ptr<EventLog> log, uint64_t from)
      : log_(std::move(log)),
        next_(std::max<uint64_t>(from, 1)),
        state_(std::make_shared<State>()) {
    state_->reactor = this;
    ++g_open_watches;
    const std::shared_ptr<State> state = state_;
    std::lock_guard<std::recursive_mutex> lock(state->mu);
    NextLocked();
  }
  void OnWriteDone(bool ok) override {
    const std::shared_ptr<State> state = state_;  // outlives `this` if OnDone runs inline
    std::lock_guard<std::recursive_mutex> lock(state->mu);
    writing_ = false;
    if (!ok) return FinishLocked(grpc::Status(grpc::StatusCode::CANCELLED, "client gone"));
    NextLocked();
  }
  void OnCancel() override {
    const std::shared_ptr<State> state = state_;
    std::lock_guard<std::recursive_mutex> lock(state->mu);
    cancelled_ = true;
    if (!writing_) FinishLocked(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled"));
  }
  void OnDone() override {
    {
      std::lock_guard<std::recursive_mutex> lock(state_->mu);
      state_->reactor = nullptr;  // a wake-up still queued finds no reactor
    }
    if (handle_ != 0) log_->Unsubscribe(handle_);
    --g_open_watches;
    delete this;
  }

 private:
  // Recursive: should gRPC ever run OnWriteDone inline inside StartWrite (or OnDone inside
  // Finish), the callback finds the lock its own thread already holds.
  struct State {
    std::recursive_mutex mu;
    WatchReactor* reactor = nullptr;
  };

  void NextLocked() {
    handle_ = 0;
    if (finished_) return;
    if (cancelled_) return FinishLocked(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled"));
    while (true) {
      const bool ended = log_->ended();
      if (ended && next_ >= log_->next_seq() && sent_any_) return FinishLocked(grpc::Status::OK);
      std::vector<EventLog::Event> batch = log_->Read(next_, 1);
      if (!batch.empty()) {
        next_ = batch[0]->seq() + 1;
        sent_any_ = true;
        buffer_ = Serialize(*batch[0]);
        writing_ = true;
        StartWrite(&buffer_);
        return;
      }
      if (log_->closed()) {
        return FinishLocked(grpc::Status(
            grpc::StatusCode::UNAVAILABLE,
            "server is shutting down; resume with from_seq = " + std::to_string(next_)));
      }
      if (ended) return FinishLocked(grpc::Status::OK);
      std::shared_ptr<State> state = state_;
      handle_ = log_->Subscribe(next_, [state] {
        std::lock_guard<std::recursive_mutex> lock(state->mu);
        if (state->reactor != nullptr) state->reactor->NextLocked();
      });
      if (handle_ != 0) return;  // woken later
    }
  }
  void FinishLocked(const grpc::Status& status) {
    if (finished_) return;
    finished_ = true;
    Finish(status);
  }

  std::shared_ptr<EventLog> log_;
  uint64_t next_;
  std::shared_ptr<State> state_;
  grpc::ByteBuffer buffer_;
  uint64_t handle_ = 0;
  bool writing_ = false, cancelled_ = false, finished_ = false, sent_any_ = false;
};

// Streams a result file chunk by chunk, reading the next chunk when the last one is written.
class FetchReactor final : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  explicit FetchReactor(DemServiceHandler::FetchPlan plan)
      : plan_(std::move(plan)), offset_(plan_.offset) {
    Next();
  }
  void OnWriteDone(bool ok) override {
    if (!ok) return Finish(grpc::Status(grpc::StatusCode::CANCELLED, "client gone"));
    if (offset_ >= plan_.ref.size) return Finish(grpc::Status::OK);
    Next();
  }
  void OnDone() override { delete this; }

 private:
  void Next() {
    StatusOr<v1::ResultChunk> chunk = DemServiceHandler::ReadChunk(plan_, offset_);
    if (!chunk.ok()) return Finish(ToGrpcStatus(chunk.status()));
    offset_ += static_cast<int64_t>(chunk->data().size());
    buffer_ = Serialize(*chunk);
    StartWrite(&buffer_);
  }

  DemServiceHandler::FetchPlan plan_;
  int64_t offset_;
  grpc::ByteBuffer buffer_;
};

// A stream that ends at once with `status`.
class RefusedStream final : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  explicit RefusedStream(const grpc::Status& status) { Finish(status); }
  void OnDone() override { delete this; }
};

}  // namespace

grpc::Status ToGrpcStatus(const Status& s) {
  using grpc::StatusCode;
  switch (s.code()) {
    case dem::StatusCode::kOk: return grpc::Status::OK;
    case dem::StatusCode::kInvalidArgument:
      return s.violations().empty() ? Refuse(StatusCode::INVALID_ARGUMENT, s.message())
                                    : WithBadRequest(s);
    case dem::StatusCode::kResourceExhausted:
      return Refuse(StatusCode::RESOURCE_EXHAUSTED, s.message());
    case dem::StatusCode::kNotFound: return Refuse(StatusCode::NOT_FOUND, s.message());
    case dem::StatusCode::kFailedPrecondition:
      return Refuse(StatusCode::FAILED_PRECONDITION, s.message());
    case dem::StatusCode::kCancelled: return Refuse(StatusCode::CANCELLED, s.message());
    case dem::StatusCode::kAborted: return Refuse(StatusCode::ABORTED, s.message());
    case dem::StatusCode::kUnavailable: return Refuse(StatusCode::UNAVAILABLE, s.message());
    case dem::StatusCode::kUnauthenticated: return Refuse(StatusCode::UNAUTHENTICATED, s.message());
    case dem::StatusCode::kInternal: break;
  }
  static std::atomic<int64_t> incidents{0};
  const int64_t n = ++incidents;
  spdlog::error("incident {}: {}", n, s.message());
  return Refuse(StatusCode::INTERNAL,
                "internal error in demd (incident " + std::to_string(n) + " in the server log)");
}

Status ParseRequest(const grpc::ByteBuffer& bytes, google::protobuf::Message* message) {
  const std::string data = Flatten(bytes);
  google::protobuf::io::CodedInputStream in(reinterpret_cast<const uint8_t*>(data.data()),
                                            static_cast<int>(data.size()));
  in.SetRecursionLimit(kMaxRequestDepth);
  if (!message->ParseFromCodedStream(&in) || !in.ConsumedEntireMessage()) {
    return InvalidArgument("request is not a valid " + message->GetTypeName() +
                           " (malformed protobuf, invalid UTF-8 in a string, or nested deeper "
                           "than " +
                           std::to_string(kMaxRequestDepth) + " levels)");
  }
  message->DiscardUnknownFields();
  return Status::Ok();
}

int GrpcDemService::open_watches() { return g_open_watches.load(); }

template <class Req, class Resp, class Fn>
grpc::ServerUnaryReactor* GrpcDemService::Unary(grpc::CallbackServerContext* ctx,
                                                const grpc::ByteBuffer* in, grpc::ByteBuffer* out,
                                                Fn fn) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  StatusOr<Caller> caller = Authenticate(*auth_, ctx);
  Req req;
  Resp resp;
  Status s = caller.ok() ? ParseRequest(*in, &req) : caller.status();
  if (s.ok()) s = fn(*caller, req, &resp);
  if (s.ok()) *out = Serialize(resp);
  reactor->Finish(ToGrpcStatus(s));
  return reactor;
}

grpc::ServerUnaryReactor* GrpcDemService::SubmitJob(grpc::CallbackServerContext* ctx,
                                                    const grpc::ByteBuffer* in,
                                                    grpc::ByteBuffer* out) {
  return Unary<v1::SubmitJobRequest, v1::SubmitJobResponse>(
      ctx, in, out, [this](const Caller& c, const auto& req, auto* resp) {
        return handler_->SubmitJob(c, req, resp);
      });
}
grpc::ServerUnaryReactor* GrpcDemService::GetJob(grpc::CallbackServerContext* ctx,
                                                 const grpc::ByteBuffer* in,
                                                 grpc::ByteBuffer* out) {
  return Unary<v1::GetJobRequest, v1::Job>(ctx, in, out,
                                           [this](const Caller& c, const auto& req, auto* resp) {
                                             return handler_->GetJob(c, req, resp);
                                           });
}
grpc::ServerUnaryReactor* GrpcDemService::ListJobs(grpc::CallbackServerContext* ctx,
                                                   const grpc::ByteBuffer* in,
                                                   grpc::ByteBuffer* out) {
  return Unary<v1::ListJobsRequest, v1::ListJobsResponse>(
      ctx, in, out, [this](const Caller& c, const auto& req, auto* resp) {
        return handler_->ListJobs(c, req, resp);
      });
}
grpc::ServerUnaryReactor* GrpcDemService::CancelJob(grpc::CallbackServerContext* ctx,
                                                    const grpc::ByteBuffer* in,
                                                    grpc::ByteBuffer* out) {
  return Unary<v1::CancelJobRequest, v1::Job>(ctx, in, out,
                                              [this](const Caller& c, const auto& req, auto* resp) {
                                                return handler_->CancelJob(c, req, resp);
                                              });
}
grpc::ServerUnaryReactor* GrpcDemService::DeleteJob(grpc::CallbackServerContext* ctx,
                                                    const grpc::ByteBuffer* in,
                                                    grpc::ByteBuffer* out) {
  return Unary<v1::DeleteJobRequest, v1::DeleteJobResponse>(
      ctx, in, out, [this](const Caller& c, const auto& req, auto* resp) {
        return handler_->DeleteJob(c, req, resp);
      });
}

StatusOr<Caller> GrpcDemService::Begin(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* in,
                                       google::protobuf::Message* req) {
  StatusOr<Caller> caller = Authenticate(*auth_, ctx);
  if (!caller.ok()) return caller.status();
  if (Status s = ParseRequest(*in, req); !s.ok()) return s;
  return caller;
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* GrpcDemService::WatchJob(
    grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* in) {
  v1::WatchJobRequest req;
  StatusOr<Caller> caller = Begin(ctx, in, &req);
  if (!caller.ok()) return new RefusedStream(ToGrpcStatus(caller.status()));
  StatusOr<std::shared_ptr<EventLog>> log = handler_->WatchLog(*caller, req);
  if (!log.ok()) return new RefusedStream(ToGrpcStatus(log.status()));
  return new WatchReactor(std::move(*log), req.from_seq());
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* GrpcDemService::FetchResult(
    grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* in) {
  v1::FetchResultRequest req;
  StatusOr<Caller> caller = Begin(ctx, in, &req);
  if (!caller.ok()) return new RefusedStream(ToGrpcStatus(caller.status()));
  StatusOr<DemServiceHandler::FetchPlan> plan = handler_->PlanFetch(*caller, req);
  if (!plan.ok()) return new RefusedStream(ToGrpcStatus(plan.status()));
  return new FetchReactor(std::move(*plan));
}

}  // namespace dem
