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
#include "server/job_queue.h"
#include "server/job_runner.h"
#include "server/spec_validation.h"

namespace {

int HardwareThreads() { return std::max(1u, std::thread::hardware_concurrency()); }

// Logs progress of a foreground run once per engine report.
class ConsoleObserver : public dem::RunObserver {
 public:
  void OnProgress(const dem::RunProgress& p) override {
    static const char* kPhase[] = {"?", "settling", "warmup", "sampling"};
    spdlog::info(
        "{:9} step {}/{} t={:.4f}s rev={:.3f} {:.3g} particle-steps/s KE={:.3e} J overlap={:.4f}",
        kPhase[static_cast<int>(p.phase)], p.step, p.total_steps, p.simulated_time_s, p.revolutions,
        p.particle_steps_per_second, p.kinetic_energy_j, p.max_overlap_ratio);
  }
  void OnFrame(const dem::FieldFrame& f) override {
    spdlog::info(
        "frame: window [{:.3f}, {:.3f}] s, {} samples, angle {:.2f} deg, flowing layer "
        "{:.4f} m, surface speed {:.3f} m/s",
        f.window_start_s, f.window_end_s, f.samples, f.angle_of_repose_deg,
        f.flowing_layer_thickness_m, f.surface_speed_m_s);
  }
};

int RunForeground(const std::string& spec_path, const std::string& out_path, int threads,
                  bool unchecked_fidelity, int64_t max_particles, int64_t max_wall_particles) {
  std::ifstream in(spec_path);
  if (!in) {
    std::fprintf(stderr, "demd run: cannot read %s\n", spec_path.c_str());
    return 2;
  }
  std::stringstream text;
  text << in.rdbuf();
  dem::v1::JobSpec spec;
  auto parsed = google::protobuf::util::JsonStringToMessage(text.str(), &spec);
  if (!parsed.ok()) {
    std::fprintf(stderr, "demd run: %s is not a JobSpec in protobuf JSON: %s\n", spec_path.c_str(),
                 parsed.ToString().c_str());
    return 2;
  }
  if (threads > 0) spec.set_threads(threads);
  dem::ServerLimits limits;
  limits.hardware_threads = HardwareThreads();
  limits.max_bed_particles = max_particles;
  limits.max_wall_particles = max_wall_particles;
  limits.check_fidelity = !unchecked_fidelity;
  auto config = dem::SpecToConfig(spec, limits);
  if (!config.ok()) {
    std::fprintf(stderr, "demd run: invalid spec: %s\n", config.status().message().c_str());
    return 2;
  }
  if (unchecked_fidelity) config->min_steps_per_contact = 1.0;  // the runtime guards still watch
  ConsoleObserver observer;
  auto info = dem::RunJobToFile(spec, *config, out_path, &observer);
  if (!info.ok()) {
    std::fprintf(stderr, "demd run: job failed: %s\n", info.status().message().c_str());
    return 1;
  }
  std::printf("%s %lld bytes sha256 %s\n", out_path.c_str(),
              static_cast<long long>(info->size_bytes), info->sha256.c_str());
  return 0;
}

int Serve(const std::string& listen, const std::string& data_dir, int workers,
          int64_t max_particles, int64_t max_wall_particles, const std::string& port_file) {
  // Block the stop signals in every thread; the main thread waits for them with sigwait below.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  dem::JobQueueOptions options;
  options.data_dir = data_dir;
  options.workers = workers;
  options.limits.max_bed_particles = max_particles;
  options.limits.max_wall_particles = max_wall_particles;
  // Each job's default share of the cores, so that N workers never oversubscribe them.
  options.limits.hardware_threads = std::max(1, HardwareThreads() / workers);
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
  spdlog::info("signal {}: shutting down", sig);
  (*queue)->Shutdown();  // first, so that watchers see the server going away
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  spdlog::info("demd stopped");
  return 0;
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
  CLI::App app{"demd: tumbler DEM server"};
  app.set_version_flag("--version", dem::VersionLine("demd"), "Print the version and git commit");
  app.require_subcommand(1);

  CLI::App* serve =
      app.add_subcommand("serve", "Queue jobs and run them on worker threads, over gRPC");
  std::string listen = "127.0.0.1:50051", data_dir = "demd-data", port_file;
  int workers = 1;
  int64_t max_particles = 2'000'000, max_wall = 3'000'000;
  serve->add_option("--listen", listen, "host:port to listen on (port 0 picks a free one)")
      ->capture_default_str();
  serve->add_option("--data-dir", data_dir, "Directory of the job store and results")
      ->capture_default_str();
  serve->add_option("--workers", workers, "Jobs run at the same time")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  serve->add_option("--max-particles", max_particles, "Largest bed particle count accepted")
      ->capture_default_str();
  serve->add_option("--max-wall-particles", max_wall, "Largest rough-wall particle count accepted")
      ->capture_default_str();
  serve->add_option("--port-file", port_file, "Write the bound port to this file once listening");

  CLI::App* run = app.add_subcommand("run", "Run one job in the foreground, no network");
  std::string spec_path, out_path = "result.h5";
  int threads = 0;
  run->add_option("--spec", spec_path, "JobSpec in protobuf JSON")->required();
  run->add_option("--out", out_path, "HDF5 result to write")->capture_default_str();
  run->add_option("--threads", threads, "Threads (0 = the spec's, else all cores)");
  // The same limits as the server's by default, so that a spec runs here exactly when it would be
  // accepted there.
  run->add_option("--max-particles", max_particles, "Largest bed particle count accepted")
      ->capture_default_str();
  run->add_option("--max-wall-particles", max_wall, "Largest rough-wall particle count accepted")
      ->capture_default_str();
  bool unchecked_fidelity = false;
  run->add_flag("--unchecked-fidelity", unchecked_fidelity,
                "Benchmarks only: run a collision time or dt_fraction that submission would refuse "
                "as unstable (bench/stability_sweep.py); the runtime guards still stop it");

  CLI11_PARSE(app, argc, argv);
  spdlog::set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%^%l%$] %v");
  if (*serve) return Serve(listen, data_dir, workers, max_particles, max_wall, port_file);
  return RunForeground(spec_path, out_path, threads, unchecked_fidelity, max_particles, max_wall);
}
