// demctl's subcommands as plain functions over a stub and output streams, so that tests can call
// them against an in-process server and check output and exit codes.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>

#include <grpcpp/grpcpp.h>

#include "dem/v1/dem.grpc.pb.h"
#include "dem/v1/dem.pb.h"

namespace dem::client {

// The exit-code contract of demctl (also printed by ExitCodeHelp()).
enum ExitCode : int {
  kExitOk = 0,
  kExitJobFailed = 1,     // watched job ended FAILED or CANCELLED; fetched file failed verification
  kExitUsage = 2,         // bad command line, flag value, unit or --spec file
  kExitUnavailable = 3,   // server unreachable, or no answer in time (DEADLINE_EXCEEDED)
  kExitNotFound = 4,      // NOT_FOUND: no such job
  kExitRejected = 5,      // INVALID_ARGUMENT, OUT_OF_RANGE or RESOURCE_EXHAUSTED from the server
  kExitPrecondition = 6,  // FAILED_PRECONDITION: fetch of an unfinished job, cancel of an ended one
  kExitLocalIo = 7,       // cannot write the output file of fetch
  kExitServerError = 8,   // any other gRPC error (INTERNAL, UNIMPLEMENTED, ...)
  kExitAuth = 9,          // UNAUTHENTICATED or PERMISSION_DENIED
};

// Footer text for `demctl --help`: the exit codes above, one per line.
std::string ExitCodeHelp();

int ExitCodeForStatus(const grpc::Status& status);
// "cannot reach server at HOST: ...", "invalid argument: <server message>", ...: what follows
// "demctl: <action>: " on stderr.
std::string DescribeStatus(const grpc::Status& status, std::string_view server, double timeout_s);

// Everything a command needs besides its own options.
struct Context {
  dem::v1::DemService::StubInterface& stub;
  std::ostream& out;
  std::ostream& err;
  std::string server = "127.0.0.1:50051";  // for messages only; the stub is already connected
  double timeout_s = 10;                   // deadline of unary calls; <= 0 means none
  std::string token;                       // bearer token sent with every call; empty = none
  double stream_renewal_s = 600;           // deadline of one watch or fetch stream (reopened)
  bool out_is_tty = false;                 // watch redraws one line with \r when true
  int terminal_columns = 80;               // the progress line is fitted to this width on a TTY
  // Streams (watch, fetch) that break with UNAVAILABLE or CANCELLED (server restart) after having
  // delivered data are resumed this many times in a row, waiting reconnect_backoff_s, doubled each
  // time and capped at 4 s.
  // Before each resume, GetJob waits up to reconnect_window_s for the server to be back.
  int max_reconnects = 5;
  double reconnect_backoff_s = 0.5;
  double reconnect_window_s = 60;
};

// The spec-related flags of `submit` as given on the command line; unset = not given. Values are
// kept as text so that unit parsing and its messages live in one place (BuildSpec).
struct SpecFlags {
  std::optional<std::string> spec_file;  // JobSpec in protobuf JSON; "-" reads stdin
  std::optional<std::string> fill, roughness, rpm, d, tumbler_diameter, warmup_revolutions,
      sample_revolutions, seed, collision_time, dt_fraction, restitution, friction, wall_friction,
      density, packing, polydispersity, settle_time, threads, name, grid_cell, frame_interval,
      fidelity;
  std::optional<bool> final_particles, mean_fields;
};

// Parses a JobSpec in protobuf's JSON mapping (proto or lowerCamel field names; unknown fields are
// errors so typos are not silently dropped). `source` names the file in messages. Throws
// UsageError.
dem::v1::JobSpec ParseSpecJson(std::string_view json, std::string_view source);

// The --spec file (if any) first, then every given flag over it. Without --spec, --fill, --rpm and
// --d are required. Ranges are left to the server. Throws UsageError.
dem::v1::JobSpec BuildSpec(const SpecFlags& flags, std::istream* stdin_stream = nullptr);

struct SubmitOptions {
  SpecFlags spec;
  // SubmitJobRequest.request_id; empty = a fresh random one. The same id is sent on each retry
  // (after UNAVAILABLE or a lost reply), so that a retry never queues a second job.
  std::string request_id;
  bool watch = false;    // after printing the id, watch the job as `demctl watch` does
  bool new_run = false;  // run even if an identical job already succeeded (SubmitJobRequest)
};
// Prints the job id alone on stdout.
int RunSubmit(Context& ctx, const SubmitOptions& options);

int RunStatus(Context& ctx, const std::string& id, bool json);

struct ListOptions {
  std::optional<std::string> state;  // queued|running|succeeded|failed|cancelled
  int limit = 100;                   // at most this many jobs, read a page at a time; 0 = all
  std::string owner;                 // admins: only this user's jobs
  bool json = false;
};
int RunList(Context& ctx, const ListOptions& options);

// Follows the job's events until its terminal state; exit code from that state (SUCCEEDED 0,
// FAILED/CANCELLED 1 with the message on stderr). A broken stream is resumed from the last seq + 1;
// if the server meanwhile restarted the job (Job.attempts grew) it is followed from seq 0 again.
int RunWatch(Context& ctx, const std::string& id, std::uint64_t from_seq = 0);

int RunCancel(Context& ctx, const std::string& id);
// Removes an ended job, its result and its checkpoint from the server.
int RunDelete(Context& ctx, const std::string& id);

struct FetchOptions {
  std::string id;
  std::string output;  // empty = "<id>.h5" in the current directory
  bool xdmf = true;    // also the XDMF view, at XdmfTargetFor(output)
};
// Streams the result into a temporary file next to the output, checks size and SHA-256 against the
// server's, and renames it into place only if both match; then the same for its XDMF view (the
// server writes the output's file name into it), unless the job has none.
int RunFetch(Context& ctx, const FetchOptions& options);
// `out.h5` -> `out.xmf`: where fetch puts the view.
std::string XdmfTargetFor(const std::string& target);

// `demctl plot RESULT.h5 -o DIR`: runs the plotting script (client/plot/dem_plot.py, matplotlib +
// h5py) on a local result file; it writes PNG files into DIR and prints their paths. No server.
struct PlotOptions {
  std::string input;
  std::string output_dir = ".";
};
// The script, the first that exists of: $DEMCTL_PLOT_SCRIPT; dem_plot.py next to the demctl
// executable (where the build tree has it); ../share/tumbler_dem/dem_plot.py from it (where
// `cmake --install` puts it). Empty if none exists. No path of the source tree is compiled in, so
// an installed demctl works wherever the build tree went.
std::string FindPlotScript();
// The interpreter: $DEMCTL_PYTHON; else /usr/bin/python3, where Debian's python3-matplotlib and
// python3-h5py (scripts/install-deps) are importable, when it exists; else python3 on PATH.
std::string PlotInterpreter();
// Exit codes: 0 drawn; 2 usage (no input, not a result file); 7 the script is missing, cannot run,
// or failed to draw (its message on stderr).
int RunPlot(std::ostream& err, const PlotOptions& options);

}  // namespace dem::client
