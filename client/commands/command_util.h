// Helpers shared by demctl's subcommands (client/commands/*.cc): deadlines, error reporting with
// demctl's exit codes, JSON output, and the reconnect policy of the streaming commands.
#pragma once

#include <chrono>
#include <string>
#include <string_view>

#include <google/protobuf/message.h>
#include <grpcpp/grpcpp.h>

#include "client/commands.h"

namespace dem::client {

// The token and the unary deadline of ctx on a call (no deadline when ctx.timeout_s <= 0).
void PrepareCall(const Context& ctx, grpc::ClientContext& call);
// The token and a stream's deadline: ctx.stream_renewal_s from now. Watch and fetch then reopen
// the stream where it stopped, so no call ever waits without a deadline.
void PrepareStream(const Context& ctx, grpc::ClientContext& call);
// DEADLINE_EXCEEDED on a stream: its renewal is due, not a failure.
bool IsRenewal(const grpc::Status& status);
// Prints "demctl: <message>" on ctx.err and returns `code`.
int Fail(Context& ctx, std::string_view message, int code);
// Fail with the described status and its exit code.
int FailStatus(Context& ctx, std::string_view action, const grpc::Status& status);
// The message in protobuf JSON, every field printed, field names as in dem.proto; indented over
// several lines, or on one line without a newline (NDJSON).
std::string ToJson(const google::protobuf::Message& message, bool one_line = false);

// `text` as a JSON string literal, quotes included (", \\ and control characters escaped).
std::string JsonQuoted(std::string_view text);

// A stream broken by the connection or by the server going away: worth resuming. demd ends open
// streams with CANCELLED when it shuts down; we never cancel our own calls before reading ends.
bool IsTransient(const grpc::Status& status);
// The wait before resume `attempt` (1, 2, ...): reconnect_backoff_s doubled each time, capped at 4
// s.
std::chrono::milliseconds Backoff(const Context& ctx, int attempt);
// GetJob with the unary deadline, or, after a broken stream, waiting up to reconnect_window_s for
// the server to come back (wait_for_ready rides out the channel's own reconnect backoff, which
// otherwise fails calls at once for a while after the server was seen down).
grpc::Status GetJob(Context& ctx, const std::string& id, dem::v1::Job* job, bool wait_for_server);
// The error of a resume that found no server within reconnect_window_s.
int FailReconnect(Context& ctx, const std::string& action, const grpc::Status& status);

// SubmitJob, retried with the same request_id after UNAVAILABLE (up to ctx.max_reconnects).
grpc::Status SubmitWithRetry(Context& ctx, const dem::v1::SubmitJobRequest& request,
                             dem::v1::SubmitJobResponse* response);
// "demctl-" and 32 random hex digits.
std::string RandomRequestId();

std::string StateLine(dem::v1::JobState state);
// Exit code and stderr message for a job that reached `state`.
int ReportTerminal(Context& ctx, const std::string& id, dem::v1::JobState state,
                   const std::string& message);

}  // namespace dem::client
