// demctl's subcommands as plain functions over a stub and output streams, so that tests can call
// them against an in-process server and check output and exit codes.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <grpcpp/grpcpp.h>

namespace CLI {
class App;
}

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
  kExitTimedOut = 10,     // wait: the job had not ended within --timeout
};

// Footer text for `demctl --help`: the exit codes above, one per line.
std::string ExitCodeHelp();

int ExitCodeForStatus(const grpc::Status& status);
// The google.rpc.BadRequest field violations (field, description) in a status's details.
std::vector<std::pair<std::string, std::string>> FieldViolations(const grpc::Status& status);
// "cannot reach server at HOST: ...", "invalid argument: <server message>", ...: what follows
// "demctl: <action>: " on stderr. Several field violations come one per line.
std::string DescribeStatus(const grpc::Status& status, std::string_view server, double timeout_s);

// Everything a command needs besides its own options.
struct Context {
  // The three that every command needs; the rest keep their defaults until set.
  Context(dem::v1::DemService::StubInterface& s, std::ostream& o, std::ostream& e)
      : stub(s), out(o), err(e) {}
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
  bool ndjson = false;  // watch and wait print each JobEvent / the final Job as one JSON line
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
  // outputs: the observables (dem.proto OutputSpec); the two lists are comma-separated lengths.
  std::optional<std::string> trajectory_seeds_x, trajectory_height, topography_planes_y, band_x_min,
      band_x_max, band_circulations, band_slab_half_width;
  std::optional<bool> trajectories, topography, wall_profiles, recirculation, band;
};

// Parses a JobSpec in protobuf's JSON mapping (proto or lowerCamel field names; unknown fields are
// errors so typos are not silently dropped). `source` names the file in messages. Throws
// UsageError.
dem::v1::JobSpec ParseSpecJson(std::string_view json, std::string_view source);

// The --spec file (if any) first, then every given flag over it. Without --spec, --fill, --rpm and
// --d are required. Ranges are left to the server. Throws UsageError.
dem::v1::JobSpec BuildSpec(const SpecFlags& flags, std::istream* stdin_stream = nullptr);
// "a,b,,c" -> {"a", "b", "", "c"}; "" -> {""}: empty items stay, for the caller to refuse. The
// list flags (--trajectory-seeds-x) and demctl sweep's lists.
std::vector<std::string> SplitCommas(const std::string& text);
// Warnings for bare numbers that are surely a unit slip: "--d 4 has no unit, so it is 4 m: did
// you mean 4mm?". Lengths without a unit are metres; these are far outside their range in metres.
std::vector<std::string> UnitSlipHints(const SpecFlags& flags);

struct SubmitOptions {
  SpecFlags spec;
  // SubmitJobRequest.request_id; empty = a fresh random one. The same id is sent on each retry
  // (after UNAVAILABLE or a lost reply), so that a retry never queues a second job.
  std::string request_id;
  bool watch = false;    // after printing the id, watch the job as `demctl watch` does
  bool new_run = false;  // run even if an identical job already succeeded (SubmitJobRequest)
  bool dry_run = false;  // validate and estimate only (SubmitJobRequest.validate_only)
  bool json = false;     // print the SubmitJobResponse as protobuf JSON instead
  std::string sweep;     // SubmitJobRequest.sweep label
};
// Prints the job id alone on stdout; with dry_run, what the job would be and cost.
int RunSubmit(Context& ctx, const SubmitOptions& options);

// `demctl sweep`: every spec flag but --spec and --name may hold a comma-separated list; the jobs
// are the Cartesian product of the lists (the last flag varying fastest), all with one sweep
// label. All are validated (validate_only) before the first is queued, so a bad combination
// queues nothing. Each job's request_id is derived from the label and its spec, so running the
// same sweep again (after an interruption) queues only the jobs it had not yet queued.
struct SweepOptions {
  SpecFlags spec;
  std::string label;     // empty = "sweep-" and the UTC time
  bool dry_run = false;  // validate and estimate every job, queue none
  bool new_run = false;
  // A point whose job from an earlier run of the sweep was cancelled or failed is queued again
  // (else that job is returned, as for every other point already there).
  bool requeue = false;
  bool json = false;  // one SubmitJobResponse per line (NDJSON)
};
// Prints one line per job: its id and the values of the swept flags; on stderr, how many were
// queued and how many were already there, by state.
int RunSweep(Context& ctx, const SweepOptions& options);

// The dry run as demctl prints it: counts, steps, memory, ETA, cached twin, effective spec.
std::string FormatDryRun(const dem::v1::DryRun& dry);

int RunStatus(Context& ctx, const std::string& id, bool json);

struct ListOptions {
  std::optional<std::string> state;  // queued|running|succeeded|failed|cancelled
  int limit = 100;                   // at most this many jobs, read a page at a time; 0 = all
  std::string owner;                 // admins: only this user's jobs
  std::string sweep;                 // only the jobs of this sweep label
  bool json = false;
};
int RunList(Context& ctx, const ListOptions& options);

// Follows the job's events until its terminal state; exit code from that state (SUCCEEDED 0,
// FAILED/CANCELLED 1 with the message on stderr). A broken stream is resumed from the last seq + 1;
// if the server meanwhile restarted the job (Job.attempts grew) it is followed from seq 0 again.
int RunWatch(Context& ctx, const std::string& id, std::uint64_t from_seq = 0);

// Waits, printing nothing, until the job ends or `timeout_s` passes (<= 0: no limit), polling
// GetJob (every 0.2 s at first, backing off to 5 s) and riding out server restarts. Prints the
// final state line (or the Job as JSON with ctx.ndjson). Exit codes as watch, and kExitTimedOut.
int RunWait(Context& ctx, const std::string& id, double timeout_s);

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
// The script `name` (dem_plot.py, dem_compare.py), the first that exists of: $DEMCTL_PLOT_SCRIPT
// (dem_plot.py itself; the others beside it); next to the demctl
// executable (where the build tree has it); ../share/tumbler_dem/dem_plot.py from it (where
// `cmake --install` puts it). Empty if none exists. No path of the source tree is compiled in, so
// an installed demctl works wherever the build tree went.
std::string FindPlotScript(const std::string& name = "dem_plot.py");
// The interpreter: $DEMCTL_PYTHON; else /usr/bin/python3, where Debian's python3-matplotlib and
// python3-h5py (scripts/install-deps) are importable, when it exists; else python3 on PATH.
std::string PlotInterpreter();
// Exit codes: 0 drawn; 2 usage (no input, not a result file); 7 the script is missing, cannot run,
// or failed to draw (its message on stderr).
int RunPlot(std::ostream& err, const PlotOptions& options);
// Runs the plotting script `name` with `args` (stdout and stderr are demctl's), with the exit
// codes of RunPlot; `action` prefixes demctl's own messages.
int RunPlotScript(std::ostream& err, const std::string& action, const std::string& name,
                  const std::vector<std::string>& args);

// `demctl compare ID... -o DIR`: fetches each job's result into DIR/<id>.h5 (verified; a file
// already there with the server's SHA-256 is kept), then runs client/plot/dem_compare.py on them:
// the scene and /summary observables side by side on stdout, overlays of trajectories,
// topography and profiles as PNGs in DIR.
struct CompareOptions {
  std::vector<std::string> ids;
  std::string output_dir = ".";
  bool json = false;  // the table as JSON (dem_compare.py --json)
};
int RunCompare(Context& ctx, const CompareOptions& options);

// The bash completion script of `app` (demctl's whole command line): every subcommand and every
// long flag, generated so that it stays current. `demctl completion bash` prints it; the build
// writes it next to demctl and installs it for bash-completion.
std::string BashCompletion(CLI::App& app);

}  // namespace dem::client
