// demd: the tumbler DEM server.
//   demd serve --listen 127.0.0.1:50051 --data-dir DIR --workers N   queue and run jobs over gRPC
//   demd run --spec job.json --out result.h5                         one job in the foreground
#include <arpa/inet.h>
#include <netdb.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <tuple>

#include <google/protobuf/util/json_util.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "common/version.h"
#include "core/engine/simd_level.h"
#include "server/auth.h"
#include "server/available_cpus.h"
#include "server/dem_service.h"
#include "server/flag_values.h"
#include "server/foreground_run.h"
#include "server/grpc_service.h"
#include "server/job_checkpointer.h"
#include "server/job_queue.h"
#include "server/job_runner.h"
#include "server/result_writer.h"
#include "server/spec_validation.h"
#include "server/subprocess.h"

namespace {

// The flags of `demd serve`.
struct ServeFlags {
  std::string listen = "127.0.0.1:50051";
  std::string port_file;
  std::string checkpoint_interval = "10min";
  bool no_bed_sharing = false;
  std::string tls_cert, tls_key, tls_client_ca, tokens;
  bool insecure = false;
  std::string max_job_memory;  // empty: 80% of the physical memory / workers
  std::string backend = "local";
  std::string slurm_max_time = "168h", slurm_signal_margin = "2min", slurm_poll_interval = "2s";
  dem::JobQueueOptions queue;  // data_dir defaults to demd-data (AddServeCommand)
};

std::string ReadFile(const std::string& path, bool* ok) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  *ok = static_cast<bool>(in);
  return text.str();
}

bool IsLoopback(const std::string& host) {
  return host == "localhost" || host.rfind("127.", 0) == 0 || host == "[::1]" || host == "::1";
}

// gRPC binds port 0 once per polling thread, each to a different free port (grpc/grpc#24730):
// pick one free port first and bind that. The port could be taken in between; then the build
// fails and we say so.
std::string ResolvePortZero(const std::string& listen) {
  const size_t colon = listen.rfind(':');
  if (colon == std::string::npos || listen.substr(colon + 1) != "0") return listen;
  std::string host = listen.substr(0, colon);
  const std::string bare =
      host.size() > 2 && host.front() == '[' ? host.substr(1, host.size() - 2) : host;
  addrinfo hints{}, *res = nullptr;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE;
  if (getaddrinfo(bare.empty() ? nullptr : bare.c_str(), "0", &hints, &res) != 0) return listen;
  int port = 0;
  const int fd = socket(res->ai_family, SOCK_STREAM, 0);
  if (fd >= 0 && bind(fd, res->ai_addr, res->ai_addrlen) == 0) {
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    port = addr.ss_family == AF_INET6 ? ntohs(reinterpret_cast<sockaddr_in6*>(&addr)->sin6_port)
                                      : ntohs(reinterpret_cast<sockaddr_in*>(&addr)->sin_port);
  }
  if (fd >= 0) close(fd);
  freeaddrinfo(res);
  return port == 0 ? listen : host + ":" + std::to_string(port);
}

// TLS from --tls-cert/--tls-key (and --tls-client-ca: clients must show a certificate it signed),
// else plaintext.
std::shared_ptr<grpc::ServerCredentials> ServerCredentials(const ServeFlags& f, bool* ok) {
  *ok = true;
  if (f.tls_cert.empty() && f.tls_key.empty()) return grpc::InsecureServerCredentials();
  if (f.tls_cert.empty() || f.tls_key.empty()) {
    spdlog::critical("--tls-cert and --tls-key go together");
    *ok = false;
    return nullptr;
  }
  grpc::SslServerCredentialsOptions opts;
  bool read_cert = false, read_key = false, read_ca = true;
  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  pair.cert_chain = ReadFile(f.tls_cert, &read_cert);
  pair.private_key = ReadFile(f.tls_key, &read_key);
  opts.pem_key_cert_pairs.push_back(pair);
  if (!f.tls_client_ca.empty()) {
    opts.pem_root_certs = ReadFile(f.tls_client_ca, &read_ca);
    opts.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  if (!read_cert || !read_key || !read_ca) {
    spdlog::critical("cannot read {}", !read_cert  ? f.tls_cert
                                       : !read_key ? f.tls_key
                                                   : f.tls_client_ca);
    *ok = false;
    return nullptr;
  }
  return grpc::SslServerCredentials(opts);
}

// Safe by default: an address other than loopback needs TLS and tokens, or --insecure.
bool CheckExposure(const ServeFlags& f) {
  const std::string host = f.listen.substr(0, f.listen.rfind(':'));
  const bool tls = !f.tls_cert.empty(), tokens = !f.tokens.empty();
  if (IsLoopback(host) || (tls && tokens)) return true;
  const std::string missing = !tls && !tokens ? "TLS (--tls-cert, --tls-key) and tokens (--tokens)"
                              : !tls          ? "TLS (--tls-cert, --tls-key)"
                                              : "tokens (--tokens)";
  if (!f.insecure) {
    spdlog::critical(
        "refusing to listen on {} without {}: anyone who reaches it could {}. Add "
        "them, listen on loopback, or pass --insecure",
        f.listen, missing,
        tokens ? "read the tokens on the wire" : "list, cancel and fetch every job");
    return false;
  }
  spdlog::warn("--insecure: listening on {} without {}", f.listen, missing);
  return true;
}

// The --slurm-* flags into options; false (logged) on a bad value.
bool SlurmFlags(const ServeFlags& f, dem::SlurmOptions& o) {
  for (const auto& [flag, text, out] :
       {std::tuple{"--slurm-max-time", &f.slurm_max_time, &o.max_time_s},
        std::tuple{"--slurm-signal-margin", &f.slurm_signal_margin, &o.signal_margin_s},
        std::tuple{"--slurm-poll-interval", &f.slurm_poll_interval, &o.poll_interval_s}}) {
    auto seconds = dem::ParseDurationSeconds(*text);
    if (!seconds.ok()) {
      spdlog::critical("{}: {}", flag, seconds.status().message());
      return false;
    }
    *out = *seconds;
  }
  if (o.max_time_s < 60) {
    spdlog::critical("--slurm-max-time {}: Slurm's time limits are whole minutes, at least 1min",
                     f.slurm_max_time);
    return false;
  }
  if (o.signal_margin_s >= o.max_time_s) {
    spdlog::critical("--slurm-signal-margin {} must be shorter than --slurm-max-time {}",
                     f.slurm_signal_margin, f.slurm_max_time);
    return false;
  }
  if (o.demd_path.empty()) {
    // This very binary: batch jobs run the demd that accepted the job (same engine build).
    std::error_code ec;
    o.demd_path = std::filesystem::canonical("/proc/self/exe", ec).string();
  }
  for (const std::string& cmd : {o.sbatch, o.squeue, o.scancel}) {
    auto found = dem::RunCommand({cmd, "--version"}, 30);
    if (!found.ok() || found->exit_code != 0) {
      spdlog::critical("--backend slurm: `{} --version` failed ({}); is Slurm installed here?", cmd,
                       found.ok() ? found->err : found.status().message());
      return false;
    }
  }
  return true;
}

int Serve(const ServeFlags& flags, double checkpoint_interval_s) {
  const std::string& data_dir = flags.queue.data_dir;
  const std::string& port_file = flags.port_file;
  const int workers = flags.queue.workers;
  if (!CheckExposure(flags)) return 2;
  bool creds_ok = false;
  std::shared_ptr<grpc::ServerCredentials> creds = ServerCredentials(flags, &creds_ok);
  if (!creds_ok) return 2;
  auto auth = dem::Authenticator::Open(flags.tokens);
  if (!auth.ok()) {
    spdlog::critical("{}", auth.status().message());
    return 2;
  }
  // Block the stop signals and SIGHUP in every thread; the main thread waits for them below.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  dem::JobQueueOptions options = flags.queue;
  options.checkpoint_interval_s = checkpoint_interval_s;
  options.share_settled_beds = !flags.no_bed_sharing;
  const bool slurm = flags.backend == "slurm";
  // Each job's default share of the cores, so that N workers never oversubscribe them; with
  // Slurm each job has its own allocation (--cpus-per-task).
  const int share = slurm ? 1 : workers;
  options.limits.hardware_threads = std::max(1, dem::HardwareThreads() / share);
  const double physical = static_cast<double>(sysconf(_SC_PHYS_PAGES)) * sysconf(_SC_PAGESIZE);
  options.max_job_memory_bytes = 0.8 * physical / share;
  if (slurm) {
    options.backend = dem::JobQueueOptions::Backend::kSlurm;
    if (!SlurmFlags(flags, options.slurm)) return 2;
  }
  if (!flags.max_job_memory.empty()) {
    auto bytes = dem::ParseByteSize(flags.max_job_memory);
    if (!bytes.ok()) {
      spdlog::critical("--max-job-memory: {}", bytes.status().message());
      return 2;
    }
    options.max_job_memory_bytes = *bytes;
  }
  auto queue = dem::JobQueue::Open(options);
  if (!queue.ok()) {
    spdlog::critical("{}", queue.status().message());
    return 1;
  }
  dem::DemServiceHandler handler(queue->get());
  dem::GrpcDemService service(&handler, auth->get());

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  const std::string listen = ResolvePortZero(flags.listen);
  builder.AddListeningPort(listen, creds, &port);
  builder.RegisterService(&service);
  builder.SetMaxReceiveMessageSize(dem::kMaxRequestBytes);
  builder.SetMaxSendMessageSize(16 << 20);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    spdlog::critical("cannot listen on {}", listen);
    return 1;
  }
  const std::string host = listen.substr(0, listen.rfind(':'));
  const dem::CpuGrant cpus = dem::GrantedCpus();
  spdlog::info(
      "demd listening on {}:{} ({}, {}; data dir {}, {} workers, at most {:.3g} GiB "
      "per job; {} CPUs granted by the {}, {} threads per job by default)",
      host, port, flags.tls_cert.empty() ? "plaintext" : "TLS",
      (*auth)->open() ? "no tokens: one local user" : "tokens", data_dir, workers,
      options.max_job_memory_bytes / double(1 << 30), cpus.cpus, cpus.source,
      options.limits.hardware_threads);
  if (!port_file.empty()) {
    std::ofstream(port_file + ".tmp") << port << "\n";
    std::rename((port_file + ".tmp").c_str(), port_file.c_str());
  }
  (*queue)->Start();

  int sig = 0;
  while (sigwait(&signals, &sig) == 0 && sig == SIGHUP) {
    if (dem::Status s = (*auth)->Reload(); !s.ok())
      spdlog::error("SIGHUP: tokens not reloaded, the old ones stay in force: {}", s.message());
  }
  spdlog::info("signal {}: draining (running jobs are checkpointed, new ones refused)", sig);
  // Health first, so that load balancers and scripts stop sending; then the queue refuses
  // submissions (UNAVAILABLE), checkpoints each running job at its current step and stops.
  server->GetHealthCheckService()->SetServingStatus(false);
  const auto drain_start = std::chrono::steady_clock::now();
  (*queue)->Shutdown();  // before the server, so that watchers see the server going away
  spdlog::info(
      "drained in {:.2f} s",
      std::chrono::duration<double>(std::chrono::steady_clock::now() - drain_start).count());
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  spdlog::info("demd stopped");
  return 0;
}

// --backend and the --slurm-* flags (docs/scale.md).
void AddSlurmFlags(CLI::App* serve, ServeFlags& f) {
  serve
      ->add_option("--backend", f.backend,
                   "Where jobs run: local (worker threads) or slurm (sbatch)")
      ->check(CLI::IsMember({"local", "slurm"}))
      ->capture_default_str();
  dem::SlurmOptions& sl = f.queue.slurm;
  serve->add_option("--slurm-partition", sl.partition, "sbatch --partition (default: Slurm's)");
  serve->add_option("--slurm-account", sl.account, "sbatch --account (default: the user's)");
  serve->add_option("--slurm-sbatch-arg", sl.extra_args,
                    "Extra sbatch argument, repeatable, e.g. --slurm-sbatch-arg=--qos=long");
  serve->add_option(
      "--slurm-demd", sl.demd_path,
      "demd binary the batch jobs run, on the shared file system (default: this one)");
  serve
      ->add_option("--slurm-max-time", f.slurm_max_time,
                   "Cap of a batch job's time limit (the job is resubmitted to resume after it)")
      ->capture_default_str();
  serve
      ->add_option("--slurm-signal-margin", f.slurm_signal_margin,
                   "Before its time limit a batch job is told to checkpoint (sbatch --signal)")
      ->capture_default_str();
  serve->add_option("--slurm-poll-interval", f.slurm_poll_interval, "Between squeue polls")
      ->capture_default_str();
}

void AddServeCommand(CLI::App* serve, ServeFlags& f) {
  f.queue.data_dir = "demd-data";
  serve->add_option("--listen", f.listen, "host:port to listen on (port 0 picks a free one)")
      ->capture_default_str();
  serve->add_option("--data-dir", f.queue.data_dir, "Directory of the job store and results")
      ->capture_default_str();
  serve->add_option("--workers", f.queue.workers, "Jobs run at the same time")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  serve
      ->add_option("--max-particles", f.queue.limits.max_bed_particles,
                   "Largest bed particle count accepted")
      ->capture_default_str();
  serve
      ->add_option("--max-wall-particles", f.queue.limits.max_wall_particles,
                   "Largest rough-wall particle count accepted")
      ->capture_default_str();
  serve->add_option("--port-file", f.port_file, "Write the bound port to this file once listening");
  serve->add_option("--tls-cert", f.tls_cert, "PEM certificate chain of the server (TLS)");
  serve->add_option("--tls-key", f.tls_key, "PEM private key of the server (TLS)");
  serve->add_option("--tls-client-ca", f.tls_client_ca,
                    "PEM CA: clients must present a certificate it signed (mutual TLS)");
  serve->add_option("--tokens", f.tokens,
                    "Token file, one `TOKEN USER ROLE` per line (ROLE user|admin), mode 600; "
                    "reloaded on SIGHUP");
  serve->add_flag("--insecure", f.insecure,
                  "Allow an address other than loopback without TLS and tokens");
  dem::QuotaOptions& q = f.queue.quotas;
  serve->add_option("--max-queued-per-user", q.max_queued_per_user, "0 = no limit")
      ->capture_default_str();
  serve->add_option("--max-running-per-user", q.max_running_per_user, "0 = up to --workers")
      ->capture_default_str();
  serve
      ->add_option("--max-job-particle-steps", q.max_job_particle_steps,
                   "Bed particles x estimated steps of one job; 0 = no limit")
      ->capture_default_str();
  serve
      ->add_option("--max-user-particle-steps-per-day", q.max_user_particle_steps_per_day,
                   "Of one user's jobs submitted in the last 24 h; 0 = no limit")
      ->capture_default_str();
  serve->add_option("--max-job-memory", f.max_job_memory,
                    "Largest memory estimate of a job, e.g. 8GiB (default 80% of the physical "
                    "memory / workers)");
  serve
      ->add_option("--worker-nice", f.queue.worker_nice,
                   "Nice value of the simulation threads, above the service threads' (0 = same)")
      ->check(CLI::Range(0, 19))
      ->capture_default_str();
  serve
      ->add_option("--max-crashes", f.queue.max_crashes,
                   "A job during which demd died this many times is FAILED, not rerun")
      ->capture_default_str();
  serve
      ->add_option("--retain-days", f.queue.retain_days,
                   "Delete ended jobs (record, result) this many days after they end; 0 = keep")
      ->capture_default_str();
  serve->add_flag("--no-bed-sharing", f.no_bed_sharing,
                  "Do not share settled beds between jobs (DATA_DIR/beds/; on by default)");
  AddSlurmFlags(serve, f);
  serve
      ->add_option("--checkpoint-interval", f.checkpoint_interval,
                   "Wall time between checkpoints of a running job (e.g. 30s, 10min, 2h)")
      ->capture_default_str();
}

void AddRunCommand(CLI::App* run, dem::ForegroundOptions& fg, std::string& interval) {
  run->footer(
      "Exit codes: 0 result written; 1 job failed; 2 bad spec, flag or unusable checkpoint;\n"
      "3 stopped by SIGTERM/SIGINT without --checkpoint; 75 stopped by SIGTERM/SIGINT and\n"
      "checkpointed: run the same command again to resume.");
  run->add_option("--spec", fg.spec_path, "JobSpec in protobuf JSON")->required();
  run->add_option("--out", fg.out_path, "HDF5 result to write")->capture_default_str();
  run->add_option("--threads", fg.threads, "Threads (0 = the spec's, else all cores)");
  // The same limits as the server's by default, so that a spec runs here exactly when it would be
  // accepted there.
  run->add_option("--max-particles", fg.max_particles, "Largest bed particle count accepted")
      ->capture_default_str();
  run->add_option("--max-wall-particles", fg.max_wall_particles,
                  "Largest rough-wall particle count accepted")
      ->capture_default_str();
  run->add_option("--checkpoint", fg.checkpoint_path,
                  "Checkpoint file: resumed from when it exists, written every interval, at each "
                  "phase change and on SIGTERM/SIGINT (then exit 75)");
  run->add_option("--checkpoint-interval", interval,
                  "Wall time between checkpoints (e.g. 30s, 10min, 2h)")
      ->capture_default_str();
  run->add_option("--job-id", fg.job_id, "Job id in the result's /provenance and the checkpoint")
      ->capture_default_str();
  run->add_option("--events", fg.events_path,
                  "Append each progress report and mean-field frame to this file as a JobEvent "
                  "JSON line (how a Slurm batch job streams progress to demd)");
  run->add_flag("--unchecked-fidelity", fg.unchecked_fidelity,
                "Benchmarks only: run a collision time or dt_fraction that submission would refuse "
                "as unstable (bench/stability_sweep.py); the runtime guards still stop it");
}

// OpenMP's wait policy. libgomp reads OMP_WAIT_POLICY and GOMP_SPINCOUNT once, in its constructor
// (before main), and by default a thread that waits at a barrier or between parallel regions
// spins 300,000 pause instructions first (about 7 ms on this project's EPYC, 20-35 ns each): with
// the cores shared (another job, the other worker of `demd serve`, a busy loop) that spin takes
// the core that the thread it waits for needs (issue 19: a 2-thread job 5.7 times slower beside
// another one). So when the user set neither variable, demd sets kOmpWaitVariable and re-executes
// itself once (the same pid, argv and environment, marked by kOmpChosenMarker); a user's choice is
// kept. Measured on bench-4mm (bench/RESULTS.md, "Contention (issue 19, item 1)"):
// the 2-thread job beside another engineer's job ran at 3.1e6 and 2.7e6 particle-steps/s with
// libgomp's default, 8.0e6 and 7.2e6 with GOMP_SPINCOUNT=1000 (25-35 us) and 8.5e6 and 8.4e6
// with OMP_WAIT_POLICY=passive (no spin: the futex at once); with a busy loop added, 4.2e6 and
// 4.9e6 against 6.8e6 and 5.9e6 (runs of 6 to 25 s, 7,000 steps). Passive it is. What a spin
// would save on idle cores is a futex wake per parallel region (a few per step, 5-10 us each);
// the machine was never idle while this was measured, so the 0-competitor row of
// bench/contention.sh against the former binary is what bounds that cost.
constexpr const char* kOmpWaitVariable = "OMP_WAIT_POLICY";
constexpr const char* kOmpWaitValue = "passive";
constexpr const char* kOmpChosenMarker = "DEMD_OMP_WAIT_CHOSEN";

// Re-executes demd with the wait policy set, for the commands that simulate (serve, run) when the
// environment sets none; returns only if it did not (then OmpWaitPolicyLine says why).
void ChooseOmpWaitPolicy(int argc, char** argv) {
  if (argc < 2 || (std::strcmp(argv[1], "serve") != 0 && std::strcmp(argv[1], "run") != 0)) return;
  if (std::getenv("OMP_WAIT_POLICY") != nullptr || std::getenv("GOMP_SPINCOUNT") != nullptr) return;
  if (std::getenv(kOmpChosenMarker) != nullptr) return;  // the exec happened but lost the variable
  setenv(kOmpWaitVariable, kOmpWaitValue, 1);
  setenv(kOmpChosenMarker, "1", 1);
  execv("/proc/self/exe", argv);
  const int error = errno;  // exec failed: run with libgomp's default, and say so
  unsetenv(kOmpWaitVariable);
  setenv(kOmpChosenMarker, std::strerror(error), 1);
}

// One line for the log: which wait policy this process's OpenMP runs with, and who chose it.
std::string OmpWaitPolicyLine() {
  const char* policy = std::getenv("OMP_WAIT_POLICY");
  const char* spins = std::getenv("GOMP_SPINCOUNT");
  const char* marker = std::getenv(kOmpChosenMarker);
  std::string line = "OpenMP waits: ";
  if (policy == nullptr && spins == nullptr) {
    line += "libgomp's default (300000 spins)";
  } else {
    if (policy != nullptr) line += std::string("OMP_WAIT_POLICY=") + policy + " ";
    if (spins != nullptr) line += std::string("GOMP_SPINCOUNT=") + spins + " ";
    line.pop_back();
  }
  if (marker == nullptr) {
    line += ", from the environment";
  } else if (std::strcmp(marker, "1") == 0) {
    line += ", set by demd";
  } else {
    line += std::string(", demd could not re-execute itself to set ") + kOmpWaitVariable + "=" +
            kOmpWaitValue + " (" + marker + ")";
  }
  // Children (a Slurm batch `demd run`, subprocesses) see the variable as the environment's.
  unsetenv(kOmpChosenMarker);
  return line;
}

}  // namespace

int main(int argc, char** argv) {
  ChooseOmpWaitPolicy(argc, argv);
#if defined(DEM_ISA_X86_64_V3)
  // Built for x86-64-v3 (CMakeLists.txt, DEM_ISA): refuse clearly rather than die of SIGILL.
  __builtin_cpu_init();
  if (!__builtin_cpu_supports("avx2") || !__builtin_cpu_supports("fma")) {
    std::fprintf(stderr,
                 "demd: this build needs an x86-64-v3 CPU (AVX2, FMA); rebuild with "
                 "-DDEM_ISA=baseline for this machine\n");
    return 2;
  }
#endif
  // A file-size limit (RLIMIT_FSIZE) then fails the write with EFBIG, reported with its path,
  // instead of killing demd.
  signal(SIGXFSZ, SIG_IGN);
  dem::InitHdf5ForProcess();
  CLI::App app{"demd: tumbler DEM server"};
  app.set_version_flag("--version", dem::VersionLine("demd"), "Print the version and git commit");
  app.require_subcommand(1);
  app.footer(
      std::string("Environment: with neither OMP_WAIT_POLICY nor GOMP_SPINCOUNT set, serve and run "
                  "set ") +
      kOmpWaitVariable + "=" + kOmpWaitValue +
      " (waiting OpenMP threads sleep instead of spinning, so that a shared core goes to "
      "the thread waited for); either variable set is kept. DEM_SIMD=avx2 runs the 4-lane "
      "contact law on a CPU with AVX-512 (the same results, for timing comparisons).");

  ServeFlags serve_flags;
  CLI::App* serve =
      app.add_subcommand("serve", "Queue jobs and run them on worker threads, over gRPC");
  AddServeCommand(serve, serve_flags);
  dem::ForegroundOptions fg;
  std::string run_interval = "10min";
  AddRunCommand(app.add_subcommand("run", "Run one job in the foreground, no network"), fg,
                run_interval);

  CLI11_PARSE(app, argc, argv);
  spdlog::set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%^%l%$] %v");
  spdlog::info("{}", OmpWaitPolicyLine());
  spdlog::info("contact law SIMD level: {} (AVX-512 {}; DEM_SIMD=avx2 caps it)",
               dem::SimdLevelName(dem::ResolveSimdLevel(dem::SimdLevel::kAuto)),
               dem::Avx512Supported() ? "available" : "not available on this CPU or build");
  auto interval =
      dem::ParseDurationSeconds(*serve ? serve_flags.checkpoint_interval : run_interval);
  if (!interval.ok()) {
    std::fprintf(stderr, "demd: --checkpoint-interval: %s\n", interval.status().message().c_str());
    return 2;
  }
  if (*serve) return Serve(serve_flags, *interval);
  fg.checkpoint_interval_s = *interval;
  return dem::RunForeground(fg);
}
