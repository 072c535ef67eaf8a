// RunSimulation: the protocol of SPEC "Protocol" on top of World, one function per phase.
//   1. Build the scene: N = BedParticleCount particles placed at random, the wall
//      (core/scene/scene_builder.h); check that the time step resolves the contact.
//   2. Settle under gravity without rotation until the bed is at rest (mean kinetic energy per
//      particle below 1e-3 m g d, checked at every guard interval once the particles have had time
//      to fall through the placement region) or settle_time is reached.
//   3. Rotate warmup_revolutions, then 4. sample_revolutions while the analyzers accumulate
//      (core/run/sampling.h); 5. gather what the result file stores.
// Every kGuardInterval steps: stability guards, the stop request, progress
// (core/run/step_driver.h).
#include "core/run/run_simulation.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <utility>

#include <omp.h>
#include <spdlog/spdlog.h>

#include "core/run/collision_probe.h"
#include "core/run/run_log.h"
#include "core/run/sampling.h"
#include "core/run/stability_guard.h"
#include "core/run/step_driver.h"
#include "core/scene/scene_builder.h"

namespace dem {
namespace {

// Settled: mean KE per particle < kRestFraction m g d, i.e. rms speed below sqrt(2e-3 g d) (9 mm/s
// for d = 4 mm), a few percent of the wall speed omega R (0.11 m/s at 15 rpm): what creeps on below
// that is erased by the first fraction of a revolution anyway.
constexpr double kRestFraction = 1e-3;
constexpr int64_t kParticlesPerThread = 2000;

Status CheckConfig(const SimConfig& c) {
  if (!(c.tumbler_radius > 0.0)) return InvalidArgument("tumbler_radius must be > 0");
  if (!(c.d > 0.0) || c.d >= c.tumbler_radius) return InvalidArgument("d must be in (0, R)");
  if (!(c.fill > 0.0) || c.fill >= 1.0) return InvalidArgument("fill must be in (0, 1)");
  if (!(c.polydispersity >= 0.0) || c.polydispersity >= 1.0)
    return InvalidArgument("polydispersity must be in [0, 1)");
  if (!(c.restitution > 0.0) || c.restitution > 1.0)
    return InvalidArgument("restitution must be in (0, 1]");
  if (!(c.collision_time > 0.0) || !(c.dt_fraction > 0.0))
    return InvalidArgument("collision_time and dt_fraction must be > 0");
  if (!(c.rpm > 0.0)) return InvalidArgument("rpm must be > 0");
  if (c.roughness < 0.0) return InvalidArgument("roughness must be >= 0");
  if (c.friction < 0.0 || c.wall_friction < 0.0) return InvalidArgument("friction must be >= 0");
  const OutputConfig& o = c.outputs;
  if (o.band && (!(o.band_x_min < o.band_x_max) || o.band_circulations < 1 ||
                 !(o.band_slab_half_width >= 0.0)))
    return InvalidArgument(
        "band needs band_x_min < band_x_max, band_circulations >= 1 and "
        "band_slab_half_width >= 0");
  return Status::Ok();
}

// Every particle falling the whole tumbler height plus moving at the wall speed: no state of the
// scene comes near it, an unstable integration soon exceeds it.
GuardLimits LimitsOf(const SimConfig& config, const Scene& scene) {
  GuardLimits limits;
  limits.max_overlap_ratio = 0.2;
  const double wall_speed = config.omega() * config.tumbler_radius;
  limits.max_kinetic_energy = static_cast<double>(scene.bed_particles) *
                              SphereMass(config.density, config.d) *
                              (2.0 * kGravity * config.tumbler_radius + wall_speed * wall_speed);
  limits.escape_radius = config.tumbler_radius + config.roughness + scene.d_max;
  limits.dt_fraction = config.dt_fraction;
  limits.min_steps_per_contact = config.min_steps_per_contact;
  limits.restitution = config.restitution;
  return limits;
}

// /particles in insertion order (ids), flat N x 3.
void CopyFinalParticles(const Particles& p, RunOutput* out) {
  out->position.assign(3 * p.size(), 0.0);
  out->velocity.assign(3 * p.size(), 0.0);
  out->angular_velocity.assign(3 * p.size(), 0.0);
  out->diameter.assign(p.size(), 0.0);
  out->particle_id.assign(p.size(), 0);
  for (size_t k = 0; k < p.size(); ++k) {
    const size_t i = static_cast<size_t>(p.id[k]);
    for (int a = 0; a < 3; ++a) {
      out->position[3 * i + a] = p.x[k][a];
      out->velocity[3 * i + a] = p.v[k][a];
      out->angular_velocity[3 * i + a] = p.w[k][a];
    }
    out->diameter[i] = 2.0 * p.radius[k];
    out->particle_id[i] = p.id[k];
  }
}

// /wall: the wall spheres in their own frame, the backing shell and the widest hole against the
// smallest bed particle; how many bed particles ended behind the layer's mid-surface.
void CopyWallLayer(const Scene& scene, const World& world, RunOutput* out) {
  const Particles& p = world.particles();
  out->bed_smallest_diameter_m = scene.d_min;
  const RoughWall* wall = world.rough_wall();
  if (wall == nullptr) return;
  out->wall_position.reserve(3 * wall->size());
  for (const Vec3& c : wall->centres())
    out->wall_position.insert(out->wall_position.end(), {c[0], c[1], c[2]});
  out->wall_diameter.assign(wall->size(), wall->diameter());
  out->wall_angle_rad = world.tumbler_angle();
  out->backing_shell_radius_m = scene.backing_shell_radius;
  out->wall_largest_hole_m = scene.wall_hole.passing_diameter;
  for (int a = 0; a < 3; ++a) out->wall_largest_hole_position[a] = scene.wall_hole.centre[a];
  const double mid = scene.backing_shell_radius - 0.5 * wall->diameter();
  for (size_t k = 0; k < p.size(); ++k)
    if (p.x[k].squaredNorm() > mid * mid) ++out->particles_behind_wall;
}

// One job from its built scene to its output; the phases in the order RunSimulation calls them.
// A resumed job skips the phases its checkpoint had finished and continues the one it was in.
class JobRun : public RunState {
 public:
  JobRun(const SimConfig& config, RunObserver* observer, Scene scene)
      : config_(config),
        observer_(observer),
        scene_(std::move(scene)),
        world_(*scene_.world),
        guard_(LimitsOf(config, scene_)) {
    const double period = 2.0 * kPi / config.omega();
    settle_steps_ = std::max<int64_t>(1, std::llround(config.settle_time / config.dt()));
    warm_steps_ = std::llround(config.warmup_revolutions * period / config.dt());
    sample_steps_ = std::llround(config.sample_revolutions * period / config.dt());
  }

  Status CheckNumerics();
  Status Restore(Archive& ar);
  Status Settle();
  Status WarmUp();
  Status Sample();
  RunOutput Finish();

  void Visit(Archive& ar) override;
  RunPhase phase() const override { return driver_->phase(); }
  bool at_phase_start() const override {
    return driver_->phase_steps() == 0 && driver_->chunk_steps() == 0;
  }
  int64_t step() const override { return world_.step_count(); }
  double time() const override { return world_.time(); }

 private:
  void SaveCheckpoint() {
    if (observer_ != nullptr) observer_->OnCheckpoint(*this);
  }

  const SimConfig& config_;
  RunObserver* observer_;
  Scene scene_;
  World& world_;
  StabilityGuard guard_;
  std::optional<StepDriver> driver_;
  std::optional<SamplingAnalyzers> analyzers_;
  ProbedCollision probe_;
  int64_t settle_steps_ = 0, warm_steps_ = 0, sample_steps_ = 0;
  double settle_time_ = 0.0;
  double sample_wall_s_ = 0.0;

  // Settling used all of its steps: the rest test never passed before the cap (a test passing at
  // the very last step counts as capped too). From the archived settle time, so also after a
  // resume.
  bool SettleCapped() const {
    return settle_time_ > 0.0 && std::llround(settle_time_ / config_.dt()) >= settle_steps_;
  }
};

// Before the first step: the contact must be resolved by enough steps, and a head-on collision
// integrated at this dt must lose energy (core/run/stability_guard.h).
Status JobRun::CheckNumerics() {
  LogJobStart(config_, scene_);
  if (Status r = guard_.CheckResolution(0, 0.0); !r.ok()) return r;
  probe_ = ProbeHeadOnCollision(scene_.species, config_.d, config_.d, config_.dt());
  LogProbe(config_, probe_);
  if (Status r = guard_.CheckCollision(probe_, 0, 0.0); !r.ok()) return r;
  driver_.emplace(config_, observer_, &world_, &guard_);
  driver_->set_total_steps(settle_steps_ + warm_steps_ + sample_steps_);
  driver_->set_checkpoint([this] { SaveCheckpoint(); });
  return Status::Ok();
}

Status JobRun::Restore(Archive& ar) {
  Visit(ar);
  if (!ar.ok()) return InvalidArgument("checkpoint: " + ar.error());
  spdlog::info("dem job: resumed at step {} (t = {:.6g} s, phase {}, {} steps into it)",
               world_.step_count(), world_.time(), static_cast<int>(driver_->phase()),
               driver_->phase_steps());
  return Status::Ok();
}

// The header says which job the checkpoint belongs to: a checkpoint of another scene or protocol
// is refused field by field. A settled bed (saved at the start of the warm-up) may come from a job
// with another rpm or window: the steps to come are then this job's.
void JobRun::Visit(Archive& ar) {
  int64_t saved_warm = warm_steps_, saved_sample = sample_steps_;
  {
    ArchiveGroup g(ar, "job");
    ar.Field("warm_steps", saved_warm);
    ar.Field("sample_steps", saved_sample);
    for (auto [name, value] :
         {std::pair<const char*, int64_t>{"bed_particles", scene_.bed_particles},
          {"settle_steps", settle_steps_}}) {
      int64_t saved = value;
      ar.Field(name, saved);
      if (ar.loading() && saved != value)
        ar.Fail(std::string(name) + " = " + std::to_string(saved) + " in the checkpoint, " +
                std::to_string(value) + " for this job");
    }
    double dt = config_.dt();
    ar.Field("dt_s", dt);
    if (ar.loading() && dt != config_.dt()) ar.Fail("dt differs from this job's");
    ar.Field("settle_time_s", settle_time_);
  }
  if (!ar.ok()) return;
  {
    ArchiveGroup g(ar, "world");
    world_.Visit(ar);
  }
  {
    ArchiveGroup g(ar, "protocol");
    driver_->Visit(ar);
  }
  if (ar.loading() && ar.ok()) {
    const bool bed = driver_->phase() == RunPhase::kWarmup && at_phase_start();
    if (!bed && (saved_warm != warm_steps_ || saved_sample != sample_steps_))
      ar.Fail("warm_steps/sample_steps = " + std::to_string(saved_warm) + "/" +
              std::to_string(saved_sample) + " in the checkpoint, " + std::to_string(warm_steps_) +
              "/" + std::to_string(sample_steps_) + " for this job");
    if (bed) driver_->set_total_steps(world_.step_count() + warm_steps_ + sample_steps_);
  }
  if (!ar.ok() || driver_->phase() != RunPhase::kSampling) return;
  ArchiveGroup g(ar, "sampling");
  double window_start = analyzers_ ? analyzers_->window_start() : 0.0;
  ar.Field("window_start_s", window_start);
  if (ar.loading()) analyzers_.emplace(config_, sample_steps_, window_start);
  analyzers_->Visit(ar);
}

// The bed starts at rest, so wait at least the free-fall time through the placement region before
// testing for rest.
Status JobRun::Settle() {
  if (driver_->phase() > RunPhase::kSettling) return Status::Ok();  // resumed past it
  const double fall_time = std::sqrt(2.0 * scene_.region_height / kGravity);
  const double rest_energy = kRestFraction * SphereMass(config_.density, config_.d) * kGravity *
                             config_.d * static_cast<double>(scene_.bed_particles);
  Status s = driver_->Advance(
      RunPhase::kSettling, settle_steps_, [](int64_t) { return kNoObservation; }, [](double) {},
      [&](double ke) { return world_.time() >= fall_time && ke < rest_energy; });
  if (!s.ok()) return s;
  settle_time_ = world_.time();
  driver_->set_total_steps(world_.step_count() + warm_steps_ + sample_steps_);
  const double ke = world_.KineticEnergy();
  spdlog::info("dem job: settled after {:.4g} s ({} steps), KE = {:.3g} J", settle_time_,
               world_.step_count(), ke);
  if (SettleCapped()) {
    spdlog::warn(
        "dem job: settling stopped at its cap, settleTime = {:.4g} s, before the bed was at rest "
        "(KE {:.3g} J, rest below {:.3g} J): the rotation starts on a moving bed",
        config_.settle_time, ke, rest_energy);
  }
  return Status::Ok();
}

// The tumbler turns about +x: the wall at y > 0 moves up (Omega x r = w (0, -z, y)), so the bed
// rises on the y > 0 side and the free surface flows from y > 0 to y < 0.
Status JobRun::WarmUp() {
  if (driver_->phase() > RunPhase::kWarmup) return Status::Ok();
  if (driver_->phase() < RunPhase::kWarmup) {
    driver_->BeginPhase(RunPhase::kWarmup);
    SaveCheckpoint();
  }
  world_.SetTumblerAngularVelocity(config_.omega());
  driver_->set_rotation_start(settle_time_);
  return driver_->Advance(
      RunPhase::kWarmup, warm_steps_, [](int64_t) { return kNoObservation; }, [](double) {},
      [](double) { return false; });
}

Status JobRun::Sample() {
  if (driver_->phase() < RunPhase::kSampling) {
    driver_->BeginPhase(RunPhase::kSampling);
    analyzers_.emplace(config_, sample_steps_, world_.time());
    SaveCheckpoint();
  }
  const Clock::time_point start = Clock::now();
  Status s = driver_->Advance(
      RunPhase::kSampling, sample_steps_, [&](int64_t n) { return analyzers_->OnSteps(world_, n); },
      [&](double ke) { analyzers_->OnCheck(world_, ke, observer_); }, [](double) { return false; });
  if (!s.ok()) return s;
  SaveCheckpoint();  // the window complete: a resume from here only builds the result
  analyzers_->EmitLastFrame(world_, observer_);
  sample_wall_s_ = Seconds(start, Clock::now());
  driver_->Finish();
  return Status::Ok();
}

RunOutput JobRun::Finish() {
  RunOutput out;
  const int64_t n = scene_.bed_particles;
  out.particle_count = n;
  out.wall_particle_count = static_cast<int64_t>(world_.wall_particle_count());
  out.steps = world_.step_count();
  out.simulated_time_s = world_.time();
  out.wall_time_s = driver_->elapsed();
  out.particle_steps_per_second =
      sample_wall_s_ > 0.0
          ? static_cast<double>(n) * static_cast<double>(sample_steps_) / sample_wall_s_
          : 0.0;
  out.max_overlap_ratio = driver_->max_overlap();
  out.max_centre_radius_m = driver_->max_centre_radius();
  out.max_kinetic_energy_j = driver_->max_rotating_energy();
  out.numerical_restitution = probe_.restitution;
  out.numerical_restitution_max = probe_.max_restitution;
  out.numerical_collision_time_s = probe_.duration_s;
  out.kinetic_energy_j = analyzers_->MeanKineticEnergy(world_.KineticEnergy());
  out.settle_time_s = settle_time_;
  out.settle_capped = SettleCapped();
  out.lattice_placement = scene_.lattice_placement;
  out.list_builds = world_.list_builds();
  out.final_skin_m = world_.skin();
  out.threads = world_.threads();
  out.dt = config_.dt();
  out.kn_nominal = NominalStiffness(scene_.species, config_.d);
  out.gamma_n = DampingRate(scene_.species);
  if (config_.outputs.final_particles) CopyFinalParticles(world_.particles(), &out);
  CopyWallLayer(scene_, world_, &out);
  analyzers_->Collect(world_, &out);
  LogJobEnd(out);
  return out;
}

}  // namespace

// All the threads given (default: every core), but no more than one per ~2,000 particles: below
// that the per-step synchronisation costs more than the work it shares.
int JobThreads(const SimConfig& config, int64_t bed_particles) {
  const int requested = config.threads > 0 ? config.threads : omp_get_num_procs();
  return static_cast<int>(std::clamp<int64_t>(bed_particles / kParticlesPerThread, 1, requested));
}

StatusOr<RunOutput> RunSimulation(const SimConfig& config, RunObserver* observer, Archive* resume) {
  if (Status s = CheckConfig(config); !s.ok()) return s;
  StatusOr<Scene> scene =
      BuildScene(config, JobThreads(config, BedParticleCount(config)), [observer] {
        return observer != nullptr && (observer->StopRequested() || observer->DrainRequested());
      });
  if (!scene.ok()) return scene.status();
  return RunSimulation(config, std::move(*scene), observer, resume);
}

StatusOr<RunOutput> RunSimulation(const SimConfig& config, Scene scene, RunObserver* observer,
                                  Archive* resume) {
  if (Status s = CheckConfig(config); !s.ok()) return s;
  JobRun run(config, observer, std::move(scene));
  if (Status s = run.CheckNumerics(); !s.ok()) return s;
  if (resume != nullptr) {
    if (Status s = run.Restore(*resume); !s.ok()) return s;
  }
  if (Status s = run.Settle(); !s.ok()) return s;
  if (Status s = run.WarmUp(); !s.ok()) return s;
  if (Status s = run.Sample(); !s.ok()) return s;
  return run.Finish();
}

}  // namespace dem
