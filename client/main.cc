// demctl: command-line client of the demd DEM simulation service. CLI11 wiring only; the commands
// live in client/commands/ (one file per subcommand) so that tests can run them.
#include <sys/ioctl.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <tuple>

#include <grpcpp/grpcpp.h>
#include <CLI/CLI.hpp>

#include "client/commands.h"
#include "client/units.h"
#include "common/version.h"

namespace {

using dem::client::SpecFlags;

int TerminalColumns() {
  winsize ws{};
  if (::ioctl(STDOUT_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0) return ws.ws_col;
  if (const char* env = std::getenv("COLUMNS")) {
    const int columns = std::atoi(env);
    if (columns > 0) return columns;
  }
  return 80;
}

// A value flag kept as text (units are parsed later, with demctl's own messages).
void AddText(CLI::App* app, const std::string& name, const std::string& type,
             std::optional<std::string>& target, const std::string& help) {
  app->add_option_function<std::string>(
         name, [&target](const std::string& v) { target = v; }, help)
      ->type_name(type);
}

// A negatable flag: --NAME sets true, --no-NAME false, neither leaves the --spec file's value.
void AddSwitch(CLI::App* app, const std::string& name, std::optional<bool>& value,
               const std::string& help) {
  app->add_flag_function(
      "--" + name + ",!--no-" + name, [&value](std::int64_t count) { value = count > 0; }, help);
}

// The observables of OutputSpec (dem.proto), each with its default there.
void AddObservableFlags(CLI::App* submit, SpecFlags& f) {
  AddSwitch(submit, "trajectories", f.trajectories, "mean trajectories (default: on)");
  AddText(submit, "--trajectory-seeds-x", "LENGTHS", f.trajectory_seeds_x,
          "axial seeds, comma-separated, e.g. -5cm,-2cm,0; default the paper's six");
  AddText(submit, "--trajectory-height", "LENGTH", f.trajectory_height,
          "seed distance from the wall, (0, R/2]; default 2mm");
  AddSwitch(submit, "topography", f.topography, "flowing-layer topography (default: on)");
  AddText(submit, "--topography-planes-y", "LENGTHS", f.topography_planes_y,
          "planes y of the topography, comma-separated; default 3.5cm,0,-3.5cm");
  AddSwitch(submit, "wall-profiles", f.wall_profiles, "near-wall profiles a, b, c (default: on)");
  AddSwitch(submit, "recirculation", f.recirculation, "recirculation time (default: on)");
  AddSwitch(submit, "band", f.band, "band of tagged particles (default: with recirculation)");
  AddText(submit, "--band-x-min", "LENGTH", f.band_x_min, "band's axial start; default -4cm");
  AddText(submit, "--band-x-max", "LENGTH", f.band_x_max, "band's axial end; default -3cm");
  AddText(submit, "--band-circulations", "UINT", f.band_circulations,
          "circulations before the band is shown, [1, 10]; default 2");
  AddText(submit, "--band-slab-half-width", "LENGTH", f.band_slab_half_width,
          "half-width of the band's slab, [d/2, R/2]; default 1.5 d");
}

void AddSpecFlags(CLI::App* submit, SpecFlags& f) {
  submit
      ->add_option_function<std::string>(
          "--spec", [&f](const std::string& v) { f.spec_file = v; },
          "JobSpec in protobuf JSON ('-' = stdin); flags given alongside override its fields")
      ->type_name("FILE");
  AddText(submit, "--fill", "NUMBER", f.fill, "bed volume fraction of the tumbler, (0, 0.7]");
  AddText(submit, "--roughness", "LENGTH", f.roughness,
          "wall-particle diameter; 0 = smooth wall, else [0.25mm, 6mm]; default 0");
  AddText(submit, "--rpm", "NUMBER", f.rpm, "rotation speed, rev/min, [0.5, 60]");
  AddText(submit, "--d", "LENGTH", f.d, "particle diameter, [0.5mm, 8mm], e.g. 4mm");
  AddText(submit, "--tumbler-diameter", "LENGTH", f.tumbler_diameter, "[2cm, 50cm]; default 14cm");
  AddText(submit, "--warmup-revolutions", "NUMBER", f.warmup_revolutions,
          "[0, 1000]; default 1 estimated circulation, >= 0.5");
  AddText(submit, "--sample-revolutions", "NUMBER", f.sample_revolutions,
          "[0.01, 1000]; default 1.25 x band circulations, >= 1");
  AddText(submit, "--seed", "UINT", f.seed, "random seed, unsigned integer; default 1");
  AddText(submit, "--collision-time", "TIME", f.collision_time,
          "binary collision time, [10us, 10ms] and at most the scene's stable limit; default from "
          "--fidelity (reference: 1e-4s)");
  AddText(submit, "--dt-fraction", "NUMBER", f.dt_fraction,
          "collision time / time step, [10, 1000]; default from --fidelity (reference: 50)");
  AddText(submit, "--fidelity", "NAME", f.fidelity,
          "reference (tc 1e-4 s, tc/50), balanced (1e-4 s, tc/10) or fast (5e-4 s, tc/10); "
          "--collision-time and --dt-fraction override it; default reference");
  AddText(submit, "--restitution", "NUMBER", f.restitution,
          "normal restitution, [0.05, 1]; default 0.87");
  AddText(submit, "--friction", "NUMBER", f.friction,
          "particle-particle friction, [0, 2]; default 0.7");
  AddText(submit, "--wall-friction", "NUMBER", f.wall_friction,
          "particle-wall friction, [0, 2]; default = friction");
  AddText(submit, "--density", "NUMBER", f.density, "kg/m^3, [100, 20000]; default 1308");
  AddText(submit, "--packing", "NUMBER", f.packing,
          "settled bulk packing fraction, [0.3, 0.74]; default 0.6");
  AddText(submit, "--polydispersity", "NUMBER", f.polydispersity,
          "relative half width of sizes, [0, 0.2]; default 0.05");
  AddText(submit, "--settle-time", "TIME", f.settle_time,
          "longest settling, [10ms, 10s]; default 1s");
  AddText(submit, "--threads", "UINT", f.threads,
          "threads for the job, at most its share of the server's cores; 0 = the share; default 0");
  AddText(submit, "--name", "TEXT", f.name, "free label shown by list, at most 200 characters");
  AddText(submit, "--grid-cell", "LENGTH", f.grid_cell,
          "mean-field cell edge, [0.5 d, 2cm]; default 2 d");
  AddText(submit, "--frame-interval", "TIME", f.frame_interval,
          "between streamed frames, [10ms, 100s]; default 0.25s");
  // Negatable so that a flag can override a --spec file either way.
  submit->add_flag_function(
      "--final-particles,!--no-final-particles",
      [&f](std::int64_t count) { f.final_particles = count > 0; },
      "store/skip /particles at the end of the run (default: store)");
  submit->add_flag_function(
      "--mean-fields,!--no-mean-fields", [&f](std::int64_t count) { f.mean_fields = count > 0; },
      "compute/skip the time-averaged mean fields (default: compute)");
  AddObservableFlags(submit, f);
}

// Every option and subcommand of the command line.
struct Cli {
  std::string server = "127.0.0.1:50051";
  double timeout_s = 10;
  std::string token, token_file, ca, cert, key;
  dem::client::SubmitOptions submit_options;
  std::string id;
  bool json = false;
  dem::client::ListOptions list_options;
  std::string from_seq_text = "0";
  dem::client::FetchOptions fetch_options;
  dem::client::PlotOptions plot_options;
  dem::client::SweepOptions sweep_options;
  CLI::App *submit = nullptr, *status = nullptr, *list = nullptr, *watch = nullptr,
           *cancel = nullptr, *fetch = nullptr, *plot = nullptr, *del = nullptr, *sweep = nullptr,
           *wait = nullptr, *completion = nullptr, *compare = nullptr;
  dem::client::CompareOptions compare_options;
  std::string completion_shell = "bash";
  double wait_timeout_s = 0;
};

void AddGlobalOptions(CLI::App& app, Cli& c) {
  app.name("demctl");
  app.set_version_flag("--version", dem::VersionLine("demctl"), "print the version and git commit");
  app.require_subcommand(0, 1);  // none is reported below with demctl's own message
  app.fallthrough();             // global options may also come after the subcommand
  app.footer(dem::client::ExitCodeHelp());
  app.add_option("--server", c.server, "demd address HOST:PORT")
      ->envname("DEMCTL_SERVER")
      ->capture_default_str();
  app.add_option("--timeout", c.timeout_s, "deadline of each unary call, seconds; 0 = none")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--token", c.token, "bearer token of a server started with --tokens")
      ->envname("DEMCTL_TOKEN");
  app.add_option("--token-file", c.token_file, "file holding the token (first line)")
      ->envname("DEMCTL_TOKEN_FILE");
  app.add_option("--ca", c.ca, "PEM CA of a TLS server (turns TLS on)")->envname("DEMCTL_CA");
  app.add_option("--cert", c.cert, "PEM client certificate, for mutual TLS")
      ->envname("DEMCTL_CERT");
  app.add_option("--key", c.key, "PEM key of --cert")->envname("DEMCTL_KEY");
}

// submit, status, list, watch, cancel: the commands about jobs on the server.
void AddJobCommands(CLI::App& app, Cli& c) {
  c.submit = app.add_subcommand("submit", "queue a job; prints its id alone on stdout");
  AddSpecFlags(c.submit, c.submit_options.spec);
  c.submit->add_flag("--watch", c.submit_options.watch, "then watch it as `demctl watch` does");
  c.submit->add_flag("--new-run", c.submit_options.new_run,
                     "run it even if an identical job already succeeded on this server's build "
                     "(by default that result is returned at once, marked cached)");
  c.submit->add_flag("--dry-run", c.submit_options.dry_run,
                     "validate and estimate only: counts, steps, memory, run time, effective spec");
  c.submit->add_option("--sweep", c.submit_options.sweep, "sweep label of the job (list --sweep)");
  c.submit->add_flag("--json", c.submit_options.json,
                     "print the SubmitJobResponse as protobuf JSON");

  c.sweep = app.add_subcommand(
      "sweep",
      "queue the Cartesian product of comma-separated flag values (--roughness 0,1mm,2mm "
      "--fill 0.2,0.3) under one label; all are validated before any is queued");
  AddSpecFlags(c.sweep, c.sweep_options.spec);
  c.sweep->add_option("--label", c.sweep_options.label,
                      "sweep label, [A-Za-z0-9._-], at most 64; default sweep-<UTC time>");
  c.sweep->add_flag("--dry-run", c.sweep_options.dry_run, "validate and estimate every job only");
  c.sweep->add_flag("--new-run", c.sweep_options.new_run, "as submit --new-run");
  c.sweep->add_flag("--requeue", c.sweep_options.requeue,
                    "queue again the points whose job from an earlier run of this sweep was "
                    "cancelled or failed");
  c.sweep->add_flag("--json", c.sweep_options.json, "one SubmitJobResponse per line (NDJSON)");

  c.status = app.add_subcommand("status", "summary of one job");
  c.status->add_option("id", c.id, "job id")->required();
  c.status->add_flag("--json", c.json, "print the Job as protobuf JSON");

  c.list = app.add_subcommand("list", "jobs, newest first");
  c.list
      ->add_option_function<std::string>(
          "--state", [&c](const std::string& v) { c.list_options.state = v; },
          "only jobs in this state: queued, running, succeeded, failed, cancelled")
      ->type_name("STATE");
  c.list->add_option("--limit", c.list_options.limit, "at most N jobs; 0 = all")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c.list->add_option("--owner", c.list_options.owner, "admins: only this user's jobs");
  c.list->add_option("--sweep", c.list_options.sweep, "only the jobs of this sweep label");
  c.list->add_flag("--json", c.list_options.json, "print the ListJobsResponse as protobuf JSON");

  c.watch = app.add_subcommand(
      "watch", "follow a job to its end; exit 0 if it SUCCEEDED, 1 if it FAILED or was CANCELLED");
  c.watch->add_option("id", c.id, "job id")->required();
  c.watch->add_option("--from-seq", c.from_seq_text, "start at this event sequence number")
      ->type_name("UINT");
  c.watch->add_flag("--json", c.json, "each JobEvent as one line of protobuf JSON (NDJSON)");

  c.wait = app.add_subcommand(
      "wait", "block until a job ends, printing only its final state; exit codes as watch");
  c.wait->add_option("id", c.id, "job id")->required();
  c.wait->add_option("--timeout", c.wait_timeout_s,
                     "give up after this many seconds (exit 10); 0 = never. After `wait`, "
                     "--timeout is this, not the per-call deadline");
  c.wait->add_flag("--json", c.json, "print the final Job as one line of protobuf JSON");

  c.cancel = app.add_subcommand("cancel", "cancel a queued or running job");
  c.cancel->add_option("id", c.id, "job id")->required();
  c.cancel->add_flag("--json", c.json, "print the Job as one line of protobuf JSON");

  c.del = app.add_subcommand("delete", "remove an ended job: its record, result and checkpoint");
  c.del->add_option("id", c.id, "job id")->required();
  c.del->add_flag("--json", c.json, "print the DeleteJobResponse as one line of protobuf JSON");
}

// fetch and plot: the commands about result files.
void AddFileCommands(CLI::App& app, Cli& c) {
  c.fetch = app.add_subcommand(
      "fetch",
      "download the HDF5 result and its XDMF view (.xmf, for ParaView), each verified against "
      "the server's size and SHA-256");
  c.fetch->add_option("id", c.fetch_options.id, "job id")->required();
  c.fetch->add_option("-o,--output", c.fetch_options.output, "output file; default ID.h5");
  c.fetch->add_flag("--json", c.json, "one JSON line per file written: path, size_bytes, sha256");
  c.fetch->add_flag("!--no-xdmf", c.fetch_options.xdmf,
                    "skip the XDMF view (ParaView) that fetch writes next to the output as .xmf");

  c.completion = app.add_subcommand(
      "completion", "print the bash completion script (source it, or see the installed copy)");
  c.completion->add_option("shell", c.completion_shell, "bash")->check(CLI::IsMember({"bash"}));

  c.compare = app.add_subcommand(
      "compare",
      "fetch jobs' results into DIR and compare them: observables side by side, overlays of "
      "trajectories, topography and profiles (PNGs)");
  c.compare->add_option("ids", c.compare_options.ids, "job ids (two or more)")->required();
  c.compare
      ->add_option("-o,--output", c.compare_options.output_dir,
                   "directory for the fetched files and the PNGs (created)")
      ->capture_default_str();
  c.compare->add_flag("--json", c.compare_options.json,
                      "the observables as JSON, with the figures' paths");

  c.plot = app.add_subcommand(
      "plot",
      "draw the paper's figures from a local result file as PNGs (no server; needs "
      "python3 with matplotlib and h5py)");
  c.plot->add_option("result", c.plot_options.input, "HDF5 result file (from fetch)")->required();
  c.plot
      ->add_option("-o,--output", c.plot_options.output_dir,
                   "directory for the PNG files (created)")
      ->capture_default_str();
  c.plot->footer(
      "Draws trajectories_top.png, trajectories_side.png, topography.png, profiles.png and\n"
      "compacity_x0.png from what the file holds; prints each path. The script is\n"
      "dem_plot.py next to demctl or in ../share/tumbler_dem (or $DEMCTL_PLOT_SCRIPT),\n"
      "run by /usr/bin/python3 (or $DEMCTL_PYTHON).");
}

bool ReadText(const std::string& path, std::string* text) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  *text = s.str();
  return static_cast<bool>(in);
}

// TLS when --ca (or a client certificate) is given, else plaintext.
std::shared_ptr<grpc::ChannelCredentials> Credentials(const Cli& c, std::string* error) {
  if (c.ca.empty() && c.cert.empty() && c.key.empty()) return grpc::InsecureChannelCredentials();
  grpc::SslCredentialsOptions opts;
  for (auto [path, target, flag] : {std::tuple{&c.ca, &opts.pem_root_certs, "--ca"},
                                    std::tuple{&c.cert, &opts.pem_cert_chain, "--cert"},
                                    std::tuple{&c.key, &opts.pem_private_key, "--key"}}) {
    if (!path->empty() && !ReadText(*path, target)) {
      *error = std::string(flag) + ": cannot read " + *path;
      return nullptr;
    }
  }
  if (c.cert.empty() != c.key.empty()) {
    *error = "--cert and --key go together";
    return nullptr;
  }
  return grpc::SslCredentials(opts);
}

std::string Token(const Cli& c, std::string* error) {
  if (!c.token.empty() || c.token_file.empty()) return c.token;
  std::string text;
  if (!ReadText(c.token_file, &text)) *error = "--token-file: cannot read " + c.token_file;
  return text.substr(0, text.find_first_of("\r\n"));
}

// Runs the parsed subcommand against the server (plot needs none).
int Dispatch(const Cli& c) {
  if (*c.plot) return dem::client::RunPlot(std::cerr, c.plot_options);  // local: no channel
  std::string error;
  auto creds = Credentials(c, &error);
  const std::string token = Token(c, &error);
  if (!error.empty()) {
    std::cerr << "demctl: " << error << "\n";
    return dem::client::kExitUsage;
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(16 << 20);  // demd's largest message (a result chunk is 1 MiB)
  auto channel = grpc::CreateCustomChannel(c.server, creds, args);
  auto stub = dem::v1::DemService::NewStub(channel);
  dem::client::Context ctx{*stub, std::cout, std::cerr};
  ctx.server = c.server;
  ctx.token = token;
  ctx.timeout_s = c.timeout_s;
  ctx.out_is_tty = ::isatty(STDOUT_FILENO) == 1;
  ctx.terminal_columns = ctx.out_is_tty ? TerminalColumns() : 80;

  if (*c.submit) return dem::client::RunSubmit(ctx, c.submit_options);
  if (*c.sweep) return dem::client::RunSweep(ctx, c.sweep_options);
  if (*c.status) return dem::client::RunStatus(ctx, c.id, c.json);
  if (*c.list) return dem::client::RunList(ctx, c.list_options);
  if (*c.watch) {
    ctx.ndjson = c.json;
    std::uint64_t from_seq = 0;
    try {
      from_seq = dem::client::ParseUnsigned(c.from_seq_text, "--from-seq");
    } catch (const dem::client::UsageError& e) {
      std::cerr << "demctl: " << e.what() << "\n";
      return dem::client::kExitUsage;
    }
    return dem::client::RunWatch(ctx, c.id, from_seq);
  }
  ctx.ndjson = c.json;
  if (*c.wait) return dem::client::RunWait(ctx, c.id, c.wait_timeout_s);
  if (*c.cancel) return dem::client::RunCancel(ctx, c.id);
  if (*c.del) return dem::client::RunDelete(ctx, c.id);
  if (*c.fetch) return dem::client::RunFetch(ctx, c.fetch_options);
  if (*c.compare) return dem::client::RunCompare(ctx, c.compare_options);
  return dem::client::kExitUsage;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "demctl: client of demd, the tumbler DEM simulation service.\n"
      "Lengths take m, cm, mm or um (bare number = m); times take s, ms or us (bare = s)."};
  Cli c;
  AddGlobalOptions(app, c);
  AddJobCommands(app, c);
  AddFileCommands(app, c);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // CLI11's own codes are 100+; demctl promises 2 for every usage error.
    std::cerr << "demctl: " << e.what() << " (see demctl --help)\n";
    return dem::client::kExitUsage;
  }
  if (app.get_subcommands().empty()) {
    std::cerr << "demctl: no command given; expected submit, sweep, status, list, watch, wait, "
                 "cancel, delete, fetch, compare, plot or completion (see demctl --help)\n";
    return dem::client::kExitUsage;
  }
  if (*c.completion) {  // local: no channel
    std::cout << dem::client::BashCompletion(app);
    return dem::client::kExitOk;
  }
  return Dispatch(c);
}
