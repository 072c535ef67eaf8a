// demd: the tumbler DEM server.
//   demd serve --listen 127.0.0.1:50051 --data-dir DIR --workers N   queue and run jobs over gRPC
//   demd run --spec job.json --out result.h5                         one job in the foreground
#include <signal.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include <google/protobuf/util/json_util.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "common/version.h"
#include "server/dem_service.h"
#include "server/foreground_run.h"
#include "server/job_checkpointer.h"
#include "server/job_queue.h"
#include "server/job_runner.h"
#include "server/result_writer.h"
#include "server/spec_validation.h"

namespace {

// The flags of `demd serve`.
struct ServeFlags {
  std::string listen = "127.0.0.1:50051";
  std::string port_file;
  std::string checkpoint_interval = "10min";
  bool no_bed_sharing = false;
  dem::JobQueueOptions queue;  // data_dir defaults to demd-data (AddServeCommand)
};

int Serve(const ServeFlags& flags, double checkpoint_interval_s) {
  const std::string& listen = flags.listen;
  const std::string& data_dir = flags.queue.data_dir;
  const std::string& port_file = flags.port_file;
  const int workers = flags.queue.workers;
  // Block the stop signals in every thread; the main thread waits for them with sigwait below.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  dem::JobQueueOptions options = flags.queue;
  options.checkpoint_interval_s = checkpoint_interval_s;
  options.share_settled_beds = !flags.no_bed_sharing;
  // Each job's default share of the cores, so that N workers never oversubscribe them.
  options.limits.hardware_threads = std::max(1, dem::HardwareThreads() / workers);
  auto queue = dem::JobQueue::Open(options);
  if (!queue.ok()) {
    spdlog::critical("{}", queue.status().message());
    return 1;
  }
  dem::DemServiceHandler handler(queue->get());
  dem::GrpcDemService service(&handler);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(listen, grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(&service);
  builder.SetMaxSendMessageSize(16 << 20);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    spdlog::critical("cannot listen on {}", listen);
    return 1;
  }
  const std::string host = listen.substr(0, listen.rfind(':'));
  spdlog::info("demd listening on {}:{} (data dir {}, {} workers)", host, port, data_dir, workers);
  if (!port_file.empty()) {
    std::ofstream(port_file + ".tmp") << port << "\n";
    std::rename((port_file + ".tmp").c_str(), port_file.c_str());
  }
  (*queue)->Start();

  int sig = 0;
  sigwait(&stop_signals, &sig);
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
  serve->add_flag("--no-bed-sharing", f.no_bed_sharing,
                  "Do not share settled beds between jobs (DATA_DIR/beds/; on by default)");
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
  run->add_flag("--unchecked-fidelity", fg.unchecked_fidelity,
                "Benchmarks only: run a collision time or dt_fraction that submission would refuse "
                "as unstable (bench/stability_sweep.py); the runtime guards still stop it");
}

}  // namespace

int main(int argc, char** argv) {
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
