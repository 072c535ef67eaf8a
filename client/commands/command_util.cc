// Helpers shared by the subcommands, and the exit-code contract of demctl.
#include "client/commands/command_util.h"

#include "client/job_format.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <google/protobuf/util/json_util.h>

#include "google/rpc/error_details.pb.h"
#include "google/rpc/status.pb.h"

namespace dem::client {

using dem::v1::Job;
using dem::v1::JobState;

namespace {

void AddToken(const Context& ctx, grpc::ClientContext& call) {
  if (!ctx.token.empty()) call.AddMetadata("authorization", "Bearer " + ctx.token);
}

}  // namespace

void PrepareCall(const Context& ctx, grpc::ClientContext& call) {
  AddToken(ctx, call);
  if (ctx.timeout_s > 0) {
    call.set_deadline(std::chrono::system_clock::now() +
                      std::chrono::microseconds(static_cast<long long>(ctx.timeout_s * 1e6)));
  }
}

void PrepareStream(const Context& ctx, grpc::ClientContext& call) {
  AddToken(ctx, call);
  call.set_deadline(std::chrono::system_clock::now() +
                    std::chrono::microseconds(static_cast<long long>(ctx.stream_renewal_s * 1e6)));
}

bool IsRenewal(const grpc::Status& status) {
  return status.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED;
}

int Fail(Context& ctx, std::string_view message, int code) {
  ctx.err << "demctl: " << message << "\n";
  ctx.err.flush();
  return code;
}

int FailStatus(Context& ctx, std::string_view action, const grpc::Status& status) {
  return Fail(ctx, std::string(action) + ": " + DescribeStatus(status, ctx.server, ctx.timeout_s),
              ExitCodeForStatus(status));
}

std::string JsonQuoted(std::string_view text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned char>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string ToJson(const google::protobuf::Message& message, bool one_line) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = !one_line;
  // Protobuf 26 renamed the option and later releases dropped the old name; Debian 12 has 3.21.
#if defined(GOOGLE_PROTOBUF_VERSION) && GOOGLE_PROTOBUF_VERSION >= 5026000
  options.always_print_fields_with_no_presence = true;
#else
  options.always_print_primitive_fields = true;
#endif
  // Field names as in dem.proto, the same spelling a --spec file uses.
  options.preserve_proto_field_names = true;
  std::string json;
  const auto status = google::protobuf::util::MessageToJsonString(message, &json, options);
  if (!status.ok()) return "{}\n";
  return json;
}

bool IsTransient(const grpc::Status& status) {
  return status.error_code() == grpc::StatusCode::UNAVAILABLE ||
         status.error_code() == grpc::StatusCode::CANCELLED;
}

std::chrono::milliseconds Backoff(const Context& ctx, int attempt) {
  const double s = std::min(4.0, ctx.reconnect_backoff_s * std::pow(2.0, attempt - 1));
  return std::chrono::milliseconds(static_cast<long long>(std::max(0.0, s) * 1e3));
}

grpc::Status GetJob(Context& ctx, const std::string& id, Job* job, bool wait_for_server) {
  grpc::ClientContext call;
  if (wait_for_server) {
    call.set_wait_for_ready(true);
    AddToken(ctx, call);
    call.set_deadline(
        std::chrono::system_clock::now() +
        std::chrono::milliseconds(static_cast<long long>(ctx.reconnect_window_s * 1e3)));
  } else {
    PrepareCall(ctx, call);
  }
  dem::v1::GetJobRequest request;
  request.set_id(id);
  return ctx.stub.GetJob(&call, request, job);
}

int FailReconnect(Context& ctx, const std::string& action, const grpc::Status& status) {
  if (status.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED ||
      status.error_code() == grpc::StatusCode::UNAVAILABLE) {
    std::ostringstream s;
    s << action << ": server at " << ctx.server << " did not come back within "
      << ctx.reconnect_window_s << " s";
    return Fail(ctx, s.str(), kExitUnavailable);
  }
  return FailStatus(ctx, action, status);
}

std::string StateLine(JobState state) { return "state    " + std::string(StateName(state)); }

int ReportTerminal(Context& ctx, const std::string& id, JobState state,
                   const std::string& message) {
  switch (state) {
    case dem::v1::JOB_STATE_SUCCEEDED: return kExitOk;
    case dem::v1::JOB_STATE_FAILED:
      return Fail(ctx, "job " + id + " failed" + (message.empty() ? "" : ": " + message),
                  kExitJobFailed);
    default:
      return Fail(ctx, "job " + id + " was cancelled" + (message.empty() ? "" : ": " + message),
                  kExitJobFailed);
  }
}

std::string ExitCodeHelp() {
  return "Exit codes:\n"
         "  0  success (watch: job SUCCEEDED; fetch: file written and verified)\n"
         "  1  watched job ended FAILED or CANCELLED (message on stderr); fetched file failed\n"
         "     size or SHA-256 verification (nothing written)\n"
         "  2  usage: bad command line, flag value or unit, unreadable or malformed --spec file\n"
         "  3  server unreachable (UNAVAILABLE) or no answer within --timeout (DEADLINE_EXCEEDED)\n"
         "  4  no such job (NOT_FOUND)\n"
         "  5  server refused the request (INVALID_ARGUMENT, OUT_OF_RANGE, RESOURCE_EXHAUSTED);\n"
         "     its message names the field and the allowed range\n"
         "  6  job not in a state for this (FAILED_PRECONDITION): fetch of an unfinished job,\n"
         "     cancel of an ended one\n"
         "  7  local I/O error writing the fetch output; plot could not run its script or draw\n"
         "  8  any other server error (INTERNAL, UNIMPLEMENTED, ...)\n"
         "  9  not authenticated (UNAUTHENTICATED: no or unknown --token) or not allowed\n"
         " 10  wait: the job had not ended within its --timeout\n"
         "Errors are printed on stderr as 'demctl: <message>'.\n"
         "The server address is --server, else $DEMCTL_SERVER, else 127.0.0.1:50051; the token\n"
         "--token, else $DEMCTL_TOKEN, else the first line of --token-file / $DEMCTL_TOKEN_FILE;\n"
         "TLS is on with --ca / $DEMCTL_CA (and --cert/--key for mutual TLS).";
}

int ExitCodeForStatus(const grpc::Status& status) {
  switch (status.error_code()) {
    case grpc::StatusCode::OK: return kExitOk;
    case grpc::StatusCode::UNAVAILABLE:
    case grpc::StatusCode::DEADLINE_EXCEEDED: return kExitUnavailable;
    case grpc::StatusCode::NOT_FOUND: return kExitNotFound;
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::OUT_OF_RANGE:
    case grpc::StatusCode::RESOURCE_EXHAUSTED: return kExitRejected;
    case grpc::StatusCode::FAILED_PRECONDITION: return kExitPrecondition;
    case grpc::StatusCode::UNAUTHENTICATED:
    case grpc::StatusCode::PERMISSION_DENIED: return kExitAuth;
    default: return kExitServerError;
  }
}

std::vector<std::pair<std::string, std::string>> FieldViolations(const grpc::Status& status) {
  std::vector<std::pair<std::string, std::string>> out;
  google::rpc::Status details;
  if (status.error_details().empty() || !details.ParseFromString(status.error_details()))
    return out;
  for (const google::protobuf::Any& any : details.details()) {
    google::rpc::BadRequest bad;
    if (!any.UnpackTo(&bad)) continue;
    for (const auto& v : bad.field_violations()) out.emplace_back(v.field(), v.description());
  }
  return out;
}

std::string DescribeStatus(const grpc::Status& status, std::string_view server, double timeout_s) {
  // Several bad fields: one per line, from the status details, rather than the joined message.
  if (const auto violations = FieldViolations(status); violations.size() > 1) {
    std::string s =
        "invalid argument: " + std::to_string(violations.size()) + " fields are invalid:";
    for (const auto& [field, description] : violations) s += "\n  " + description;
    return s;
  }
  const std::string& m = status.error_message();
  const auto with = [&m](const char* what) {
    return m.empty() ? std::string(what) : std::string(what) + ": " + m;
  };
  switch (status.error_code()) {
    case grpc::StatusCode::OK: return "ok";
    case grpc::StatusCode::UNAVAILABLE:
      return "cannot reach server at " + std::string(server) + (m.empty() ? "" : " (" + m + ")");
    case grpc::StatusCode::DEADLINE_EXCEEDED: {
      std::ostringstream s;
      s << "no answer from server at " << server << " within " << timeout_s << " s (--timeout)";
      return s.str();
    }
    case grpc::StatusCode::NOT_FOUND: return with("not found");
    case grpc::StatusCode::INVALID_ARGUMENT: return with("invalid argument");
    case grpc::StatusCode::OUT_OF_RANGE: return with("out of range");
    case grpc::StatusCode::RESOURCE_EXHAUSTED: return with("resource exhausted");
    case grpc::StatusCode::FAILED_PRECONDITION: return with("failed precondition");
    case grpc::StatusCode::UNIMPLEMENTED: return with("not implemented by the server");
    case grpc::StatusCode::CANCELLED: return with("call cancelled");
    case grpc::StatusCode::UNAUTHENTICATED: return with("not authenticated");
    case grpc::StatusCode::PERMISSION_DENIED: return with("permission denied");
    default: {
      std::ostringstream s;
      s << "server error " << static_cast<int>(status.error_code());
      return with(s.str().c_str());
    }
  }
}

}  // namespace dem::client
