// The gRPC transport of DemServiceHandler, on the callback API: no thread is held per call or
// per open stream (a WatchJob waits as a subscription on the job's EventLog). Every method is
// registered raw (bytes in, bytes out) so that this adapter parses requests itself: a request that
// is not a valid message is INVALID_ARGUMENT (gRPC's own parser says INTERNAL), nesting is
// limited, and unknown fields are dropped here, at the boundary, before anything is stored.
// Authentication (bearer token metadata) happens here too; the handler gets a Caller.
#pragma once

#include <atomic>

#include <grpcpp/grpcpp.h>

#include "dem/v1/dem.grpc.pb.h"
#include "server/auth.h"
#include "server/dem_service.h"

namespace dem {

// Maps a Status to gRPC's. INTERNAL details (paths, SQLite text) stay in the server log: the
// client gets an incident number to quote.
grpc::Status ToGrpcStatus(const Status& status);

// Parses a request: INVALID_ARGUMENT when the bytes are not a `message`'s wire form or nest more
// than kMaxRequestDepth; unknown fields are discarded.
Status ParseRequest(const grpc::ByteBuffer& bytes, google::protobuf::Message* message);
inline constexpr int kMaxRequestDepth = 32;
// Largest request accepted, bytes (gRPC refuses bigger ones with RESOURCE_EXHAUSTED).
inline constexpr int kMaxRequestBytes = 1 << 20;

using RawDemService = v1::DemService::WithRawCallbackMethod_SubmitJob<
    v1::DemService::WithRawCallbackMethod_GetJob<v1::DemService::WithRawCallbackMethod_ListJobs<
        v1::DemService::WithRawCallbackMethod_CancelJob<
            v1::DemService::WithRawCallbackMethod_WatchJob<
                v1::DemService::WithRawCallbackMethod_FetchResult<
                    v1::DemService::WithRawCallbackMethod_DeleteJob<v1::DemService::Service>>>>>>>;

class GrpcDemService final : public RawDemService {
 public:
  GrpcDemService(DemServiceHandler* handler, const Authenticator* auth)
      : handler_(handler), auth_(auth) {}

  grpc::ServerUnaryReactor* SubmitJob(grpc::CallbackServerContext*, const grpc::ByteBuffer*,
                                      grpc::ByteBuffer*) override;
  grpc::ServerUnaryReactor* GetJob(grpc::CallbackServerContext*, const grpc::ByteBuffer*,
                                   grpc::ByteBuffer*) override;
  grpc::ServerUnaryReactor* ListJobs(grpc::CallbackServerContext*, const grpc::ByteBuffer*,
                                     grpc::ByteBuffer*) override;
  grpc::ServerUnaryReactor* CancelJob(grpc::CallbackServerContext*, const grpc::ByteBuffer*,
                                      grpc::ByteBuffer*) override;
  grpc::ServerUnaryReactor* DeleteJob(grpc::CallbackServerContext*, const grpc::ByteBuffer*,
                                      grpc::ByteBuffer*) override;
  grpc::ServerWriteReactor<grpc::ByteBuffer>* WatchJob(grpc::CallbackServerContext*,
                                                       const grpc::ByteBuffer*) override;
  grpc::ServerWriteReactor<grpc::ByteBuffer>* FetchResult(grpc::CallbackServerContext*,
                                                          const grpc::ByteBuffer*) override;

  // Open WatchJob streams now (for tests and the load bench's accounting).
  static int open_watches();

 private:
  template <class Req, class Resp, class Fn>
  grpc::ServerUnaryReactor* Unary(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* in,
                                  grpc::ByteBuffer* out, Fn fn);
  // Authenticates and parses a streaming call's request; on error the stream is finished with it.
  StatusOr<Caller> Begin(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* in,
                         google::protobuf::Message* req);

  DemServiceHandler* handler_;
  const Authenticator* auth_;
};

}  // namespace dem
