// demctl compare ID... -o DIR: the jobs' results fetched into DIR, then compared by
// client/plot/dem_compare.py (a table of observables, overlays as PNGs).
#include "client/commands.h"

#include <filesystem>
#include <sstream>

#include "client/commands/command_util.h"
#include "common/sha256.h"

namespace dem::client {

int RunCompare(Context& ctx, const CompareOptions& options) {
  if (options.ids.size() < 2) return Fail(ctx, "compare: give at least two job ids", kExitUsage);
  std::error_code ec;
  std::filesystem::create_directories(options.output_dir, ec);
  if (ec) {
    return Fail(ctx, "compare: cannot create " + options.output_dir + ": " + ec.message(),
                kExitLocalIo);
  }
  std::vector<std::string> args;
  for (const std::string& id : options.ids) {
    dem::v1::Job job;
    const grpc::Status status = GetJob(ctx, id, &job, /*wait_for_server=*/false);
    if (!status.ok()) return FailStatus(ctx, "compare " + id, status);
    const std::string path = (std::filesystem::path(options.output_dir) / (id + ".h5")).string();
    // Fetched before (a second compare of the same jobs): kept when it is the server's file.
    StatusOr<std::string> sha = Sha256HexOfFile(path);
    if (!sha.ok() || *sha != job.result_sha256()) {
      std::ostringstream quiet;  // fetch's "verified" lines would interleave with the table
      Context sink{ctx.stub, quiet, ctx.err};
      sink.server = ctx.server;
      sink.timeout_s = ctx.timeout_s;
      sink.token = ctx.token;
      sink.stream_renewal_s = ctx.stream_renewal_s;
      sink.max_reconnects = ctx.max_reconnects;
      sink.reconnect_backoff_s = ctx.reconnect_backoff_s;
      sink.reconnect_window_s = ctx.reconnect_window_s;
      const int code = RunFetch(sink, FetchOptions{id, path, /*xdmf=*/false});
      if (code != kExitOk) return code;
    }
    args.push_back(path);
  }
  args.insert(args.end(), {"-o", options.output_dir});
  if (options.json) args.push_back("--json");
  return RunPlotScript(ctx.err, "compare", "dem_compare.py", args);
}

}  // namespace dem::client
