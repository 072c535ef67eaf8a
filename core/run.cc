// RunSimulation: the protocol of SPEC "Protocol" on top of World.
//   1. Place N = BedParticleCount particles at random (core/scene_setup.h), build the wall.
//   2. Settle under gravity without rotation until the bed is at rest (mean kinetic energy per
//      particle below 1e-3 m g d, checked at every guard interval once the particles have had time
//      to fall through the placement region) or settle_time is reached.
//   3. Rotate warmup_revolutions, then sample_revolutions while the analyzers accumulate.
// Every kGuardInterval steps: stability guards, the stop request, progress (about once per second).
#include "core/run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include <omp.h>
#include <spdlog/spdlog.h>

#include "core/band_tracker.h"
#include "core/collision_probe.h"
#include "core/mean_field_accumulator.h"
#include "core/observables.h"
#include "core/recirculation.h"
#include "core/rough_wall.h"
#include "core/scene_setup.h"
#include "core/species.h"
#include "core/stability_guard.h"
#include "core/world.h"

namespace dem {
namespace {

constexpr int kGuardInterval = 200;      // steps between guard checks, stop polls, progress
// Settled: mean KE per particle < kRestFraction m g d, i.e. rms speed below sqrt(2e-3 g d) (9 mm/s for
// d = 4 mm), a few percent of the wall speed omega R (0.11 m/s at 15 rpm): what creeps on below that
// is erased by the first fraction of a revolution anyway.
constexpr double kRestFraction = 1e-3;
constexpr double kSkinFraction = 0.2;    // Verlet skin / largest diameter
constexpr int64_t kParticlesPerThread = 2000;
constexpr int64_t kNearWallSnapshots = 64;  // for the particle slip estimate
// Band snapshots are kept up to this many revolutions per requested circulation: a circulation (a
// ride up with the bed, less than a turn, then a quick run down the surface) takes about half a
// revolution (2.1 s at 15 rpm, period 4 s, in the paper), so this is ample and bounds the memory.
constexpr double kBandRevolutionsPerCirculation = 2.0;
constexpr double kBandInterval = 0.1;  // s of simulated time per band snapshot

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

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
    return InvalidArgument("band needs band_x_min < band_x_max, band_circulations >= 1 and "
                           "band_slab_half_width >= 0");
  return Status::Ok();
}

// Farthest particle centre from the tumbler centre (the origin), m.
double MaxCentreRadius(const Particles& p) {
  double r2 = 0.0;
  for (size_t i = 0; i < p.size(); ++i) r2 = std::max(r2, p.x[i].squaredNorm());
  return std::sqrt(r2);
}

// Keeps the bookkeeping of one job: counters, progress reports, guards, stop requests.
class Driver {
 public:
  Driver(const SimConfig& config, RunObserver* observer, World* world, const StabilityGuard* guard)
      : config_(config), observer_(observer), world_(world), guard_(guard),
        start_(Clock::now()), last_report_(start_) {}

  // Runs up to `max_steps` steps of `phase`, calling `each_step()` after every step and
  // `each_check()` after every guard check; stops early when `done()` returns true at a check.
  template <class EachStep, class EachCheck, class Done>
  Status Advance(RunPhase phase, int64_t max_steps, EachStep&& each_step, EachCheck&& each_check,
                  Done&& done) {
    phase_ = phase;
    Report(true);
    int64_t taken = 0;
    while (taken < max_steps) {
      const int64_t chunk = std::min<int64_t>(kGuardInterval, max_steps - taken);
      for (int64_t s = 0; s < chunk; ++s) {
        world_->Step();
        each_step();
      }
      taken += chunk;
      const double ratio = world_->TakeMaxOverlapRatio();
      interval_overlap_ = std::max(interval_overlap_, ratio);
      max_overlap_ = std::max(max_overlap_, ratio);
      kinetic_energy_ = world_->KineticEnergy();
      Status s = guard_->Check(world_->particles(), ratio, kinetic_energy_, world_->step_count(),
                               world_->time());
      if (!s.ok()) return s;
      max_centre_radius_ = std::max(max_centre_radius_, MaxCentreRadius(world_->particles()));
      if (phase != RunPhase::kSettling)
        max_rotating_energy_ = std::max(max_rotating_energy_, kinetic_energy_);
      if (observer_ != nullptr && observer_->StopRequested()) {
        std::ostringstream m;
        m << "stopped on request at step " << world_->step_count() << " (t = " << world_->time()
          << " s)";
        return Cancelled(m.str());
      }
      each_check(kinetic_energy_);
      Report(false);
      if (done(kinetic_energy_)) break;
    }
    return Status::Ok();
  }

  // A last report when the run is complete (step == total_steps).
  void Finish() {
    total_steps_ = world_->step_count();
    Report(true);
  }

  void set_total_steps(int64_t total) { total_steps_ = total; }
  void set_rotation_start(double t) { rotation_start_ = t; }
  double max_overlap() const { return max_overlap_; }
  double max_centre_radius() const { return max_centre_radius_; }
  double max_rotating_energy() const { return max_rotating_energy_; }
  double elapsed() const { return Seconds(start_, Clock::now()); }

 private:
  void Report(bool force) {
    if (observer_ == nullptr) return;
    const Clock::time_point now = Clock::now();
    const double since = Seconds(last_report_, now);
    if (!force && since < 1.0) return;
    RunProgress pr;
    pr.phase = phase_;
    pr.step = world_->step_count();
    pr.total_steps = total_steps_;
    pr.simulated_time_s = world_->time();
    pr.wall_time_s = Seconds(start_, now);
    pr.particle_steps_per_second =
        since > 0.0 ? static_cast<double>(world_->particles().size()) *
                          static_cast<double>(pr.step - last_report_step_) / since
                    : 0.0;
    pr.kinetic_energy_j = kinetic_energy_;
    pr.max_overlap_ratio = interval_overlap_;
    pr.revolutions = phase_ == RunPhase::kSettling
                         ? 0.0
                         : (world_->time() - rotation_start_) * config_.omega() / (2.0 * kPi);
    observer_->OnProgress(pr);
    last_report_ = now;
    last_report_step_ = pr.step;
    interval_overlap_ = 0.0;
  }

  const SimConfig& config_;
  RunObserver* observer_;
  World* world_;
  const StabilityGuard* guard_;
  Clock::time_point start_, last_report_;
  int64_t last_report_step_ = 0;
  int64_t total_steps_ = 0;
  RunPhase phase_ = RunPhase::kSettling;
  double rotation_start_ = 0.0;
  double kinetic_energy_ = 0.0;
  double interval_overlap_ = 0.0;
  double max_overlap_ = 0.0;
  double max_centre_radius_ = 0.0;    // m, over the guard checks
  double max_rotating_energy_ = 0.0;  // J, over the guard checks once rotating
};

}  // namespace

StatusOr<RunOutput> RunSimulation(const SimConfig& config, RunObserver* observer) {
  if (Status s = CheckConfig(config); !s.ok()) return s;
  const int64_t n = BedParticleCount(config);
  // All the threads given (default: every core), but no more than one per ~2,000 particles: below
  // that the per-step synchronisation costs more than the work it shares.
  const int requested = config.threads > 0 ? config.threads : omp_get_num_procs();
  const int threads =
      static_cast<int>(std::clamp<int64_t>(n / kParticlesPerThread, 1, requested));
  StatusOr<BedPlacement> placement = PlaceBed(config, n);
  if (!placement.ok()) return placement.status();

  Species species;
  species.density = config.density;
  species.restitution = config.restitution;
  species.collision_time = config.collision_time;
  species.friction = config.friction;
  species.wall_friction = config.wall_friction;

  const double d_max = (1.0 + config.polydispersity) * config.d;
  WorldConfig wc;
  wc.species = species;
  wc.dt = config.dt();
  wc.gravity = Vec3(0.0, 0.0, -kGravity);
  wc.skin = kSkinFraction * d_max;
  wc.threads = threads;
  World world(wc);
  for (size_t k = 0; k < placement->position.size(); ++k) {
    world.AddParticle(placement->position[k], Vec3::Zero(), placement->diameter[k]);
  }
  if (config.roughness > 0.0) {
    const double dw = config.roughness;
    // The wall's own seed stream: changing the wall does not change the bed placement.
    std::vector<Vec3> centres;
    try {
      centres = GenerateRoughWallCentres(config.tumbler_radius + 0.5 * dw, dw,
                                         config.seed ^ 0x9E3779B97F4A7C15ull);
    } catch (const std::exception& e) {
      return InvalidArgument(std::string("roughness: ") + e.what());
    }
    auto wall = std::make_shared<RoughWall>(std::move(centres), dw,
                                            0.5 * d_max + 0.5 * dw + wc.skin);
    world.SetRoughWall(wall, config.tumbler_radius);
  } else {
    world.SetSmoothWall(config.tumbler_radius);
  }

  const double dt = config.dt();
  const double omega = config.omega();
  const double period = 2.0 * kPi / omega;
  const int64_t settle_steps = std::max<int64_t>(1, std::llround(config.settle_time / dt));
  const int64_t warm_steps = std::llround(config.warmup_revolutions * period / dt);
  const int64_t sample_steps = std::llround(config.sample_revolutions * period / dt);
  const double m_nominal = SphereMass(config.density, config.d);
  const double kn_nominal = NominalStiffness(species, config.d);
  const double gamma_n = DampingRate(species);

  spdlog::info(
      "dem job: N={} wall_particles={} d={} R={} fill={} rpm={} | kn_nominal={:.6g} N/m "
      "gamma_n={:.6g} 1/s dt={:.6g} s (tc/{}) ks/kn={:.4f} skin={:.3g} m threads={}",
      n, world.wall_particle_count(), config.d, config.tumbler_radius, config.fill, config.rpm,
      kn_nominal, gamma_n, dt, config.dt_fraction, species.tangential_stiffness_ratio, wc.skin,
      threads);

  GuardLimits limits;
  limits.max_overlap_ratio = 0.2;
  const double wall_speed = omega * config.tumbler_radius;
  // Every particle falling the whole tumbler height plus moving at the wall speed: no state of the
  // scene comes near it, an unstable integration soon exceeds it.
  limits.max_kinetic_energy = static_cast<double>(n) * m_nominal *
                              (2.0 * kGravity * config.tumbler_radius + wall_speed * wall_speed);
  limits.escape_radius = config.tumbler_radius + config.roughness + d_max;
  limits.dt_fraction = config.dt_fraction;
  limits.min_steps_per_contact = config.min_steps_per_contact;
  limits.restitution = config.restitution;
  StabilityGuard guard(limits);

  if (Status r = guard.CheckResolution(0, 0.0); !r.ok()) return r;
  const ProbedCollision probe = ProbeHeadOnCollision(species, config.d, config.d, dt);
  spdlog::info("dem job: a head-on collision at this dt rebounds with e = {:.4f} (largest {:.4f}; "
               "restitution {}) after {:.4f} tc",
               probe.restitution, probe.max_restitution, config.restitution,
               probe.duration_s / config.collision_time);
  if (Status r = guard.CheckCollision(probe, 0, 0.0); !r.ok()) return r;
  Driver driver(config, observer, &world, &guard);
  driver.set_total_steps(settle_steps + warm_steps + sample_steps);

  // Settling: the bed starts at rest, so wait at least the free-fall time through the placement
  // region before testing for rest.
  const double fall_time = std::sqrt(2.0 * placement->region_height / kGravity);
  const double rest_energy = kRestFraction * m_nominal * kGravity * config.d * static_cast<double>(n);
  auto nothing = [] {};
  auto no_check = [](double) {};
  Status s = driver.Advance(RunPhase::kSettling, settle_steps, nothing, no_check, [&](double ke) {
    return world.time() >= fall_time && ke < rest_energy;
  });
  if (!s.ok()) return s;
  const double settle_time = world.time();
  const int64_t settled_steps = world.step_count();
  driver.set_total_steps(settled_steps + warm_steps + sample_steps);
  spdlog::info("dem job: settled after {:.4g} s ({} steps), KE = {:.3g} J", settle_time,
               settled_steps, world.KineticEnergy());

  // Rotation. The tumbler turns about +x: the wall at y > 0 moves up (Omega x r = w (0, -z, y)), so
  // the bed rises on the y > 0 side and the free surface flows from y > 0 to y < 0.
  world.SetTumblerAngularVelocity(omega);
  driver.set_rotation_start(settle_time);
  s = driver.Advance(RunPhase::kWarmup, warm_steps, nothing, no_check, [](double) { return false; });
  if (!s.ok()) return s;

  // Sampling.
  const double grid_cell = config.outputs.grid_cell > 0.0 ? config.outputs.grid_cell : 2.0 * config.d;
  // The analyzers of the window, each only when asked for.
  std::optional<MeanFieldAccumulator> fields;
  if (config.outputs.mean_fields) fields.emplace(config.tumbler_radius, grid_cell);
  std::optional<RecirculationTracker> recirculation;
  if (config.outputs.recirculation) recirculation.emplace(omega, config.tumbler_radius);
  // The band is timed by the measured recirculation time, so it runs only with it.
  std::optional<BandTracker> band;
  if (config.outputs.band && config.outputs.recirculation) {
    BandOptions bo;
    bo.x_min = config.outputs.band_x_min;
    bo.x_max = config.outputs.band_x_max;
    bo.slab_half_width = config.outputs.band_slab_half_width > 0.0
                             ? config.outputs.band_slab_half_width
                             : 1.5 * config.d;
    bo.circulations = config.outputs.band_circulations;
    bo.interval_s = kBandInterval;
    bo.horizon_s = bo.circulations * kBandRevolutionsPerCirculation * period;
    band.emplace(config.tumbler_radius, grid_cell, bo);
  }
  // The particle slip needs the free surface, known only at the end: keep the wall shell of the
  // bed at about kNearWallSnapshots guard checks spread over the window.
  std::optional<NearWallSnapshots> near_wall;
  if (config.outputs.mean_fields && config.outputs.wall_profiles)
    near_wall.emplace(config.tumbler_radius);
  const int64_t checks = std::max<int64_t>(1, sample_steps / kGuardInterval);
  const int64_t near_wall_every = (checks + kNearWallSnapshots - 1) / kNearWallSnapshots;
  int64_t check_index = 0;
  const int64_t sample_every = std::max<int64_t>(1, std::llround(config.dt_fraction));
  const double window_start = world.time();
  double next_frame = window_start + config.outputs.frame_interval;
  double last_frame_end = window_start;
  double ke_sum = 0.0;
  int64_t ke_count = 0;
  int64_t sampled = 0;
  const Clock::time_point sample_start = Clock::now();
  s = driver.Advance(
      RunPhase::kSampling, sample_steps,
      [&] {
        if (++sampled % sample_every != 0) return;
        if (fields) fields->Accumulate(world.particles());
        if (recirculation) recirculation->Observe(world.particles(), world.time());
        if (band) band->Observe(world.particles(), world.time());
      },
      [&](double ke) {
        ke_sum += ke;
        ++ke_count;
        if (near_wall && check_index++ % near_wall_every == 0) near_wall->Capture(world.particles());
        if (fields && observer != nullptr && config.outputs.frame_interval > 0.0 &&
            world.time() >= next_frame) {
          observer->OnFrame(fields->Frame(window_start, world.time()));
          last_frame_end = world.time();
          next_frame += config.outputs.frame_interval;
        }
      },
      [](double) { return false; });
  if (!s.ok()) return s;
  // A last frame at the window's end, whose values are the final observables.
  if (fields && observer != nullptr && config.outputs.frame_interval > 0.0 &&
      world.time() > last_frame_end)
    observer->OnFrame(fields->Frame(window_start, world.time()));
  const double sample_wall = Seconds(sample_start, Clock::now());
  driver.Finish();

  RunOutput out;
  out.particle_count = n;
  out.wall_particle_count = static_cast<int64_t>(world.wall_particle_count());
  out.steps = world.step_count();
  out.simulated_time_s = world.time();
  out.wall_time_s = driver.elapsed();
  out.particle_steps_per_second =
      sample_wall > 0.0 ? static_cast<double>(n) * static_cast<double>(sample_steps) / sample_wall
                        : 0.0;
  out.max_overlap_ratio = driver.max_overlap();
  out.max_centre_radius_m = driver.max_centre_radius();
  out.max_kinetic_energy_j = driver.max_rotating_energy();
  out.numerical_restitution = probe.restitution;
  out.numerical_restitution_max = probe.max_restitution;
  out.numerical_collision_time_s = probe.duration_s;
  out.kinetic_energy_j = ke_count > 0 ? ke_sum / static_cast<double>(ke_count) : world.KineticEnergy();
  out.settle_time_s = settle_time;
  out.threads = threads;
  out.dt = dt;
  out.kn_nominal = kn_nominal;
  out.gamma_n = gamma_n;
  if (config.outputs.final_particles) {
    const Particles& p = world.particles();
    out.position.assign(3 * p.size(), 0.0);
    out.velocity.assign(3 * p.size(), 0.0);
    out.angular_velocity.assign(3 * p.size(), 0.0);
    out.diameter.assign(p.size(), 0.0);
    for (size_t k = 0; k < p.size(); ++k) {
      const size_t i = static_cast<size_t>(p.id[k]);  // insertion order
      for (int a = 0; a < 3; ++a) {
        out.position[3 * i + a] = p.x[k][a];
        out.velocity[3 * i + a] = p.v[k][a];
        out.angular_velocity[3 * i + a] = p.w[k][a];
      }
      out.diameter[i] = 2.0 * p.radius[k];
    }
  }
  if (fields) {
    out.fields = fields->Result(window_start, world.time());
    out.observables = ComputeObservables(out.fields, config, near_wall ? &*near_wall : nullptr);
  }
  if (recirculation) {
    out.observables.recirculation_computed = true;
    out.observables.recirculation = recirculation->Result();
  }
  if (band) {
    BandDeformation b = band->Result(out.observables.recirculation_time_s());
    out.observables.band_computed = b.snapshots > 0;
    out.observables.band = std::move(b);
  }
  spdlog::info("dem job: done, {} steps, {:.3g} s wall, {:.3g} particle-steps/s (sampling), "
               "max overlap ratio {:.3g}, {} list builds",
               out.steps, out.wall_time_s, out.particle_steps_per_second, out.max_overlap_ratio,
               world.list_builds());
  const Observables& ob = out.observables;
  spdlog::info("dem job: angle of repose {:.3g} deg, surface speed {:.3g} m/s, flowing layer "
               "{:.3g} m at the centre, recirculation {:.3g} s ({} particles), {} trajectories",
               ob.angle_of_repose_deg(), ob.surface_speed_m_s(), ob.flowing_layer_thickness_m(),
               ob.recirculation_time_s(), ob.recirculation.particles, ob.trajectories.size());
  if (ob.band_computed) {
    const BandDeformation& b = ob.band;
    spdlog::info("dem job: band [{:.4g}, {:.4g}] m, {} particles tagged at t = {:.4g} s, shown at "
                 "t = {:.4g} s after {:.3g} circulations (asked {}, T = {:.3g} s), {} snapshots of "
                 "{:.3g} s, slab |y| <= {:.3g} m",
                 b.x_min_m, b.x_max_m, b.tagged_particles, b.tag_time_s, b.time_s, b.circulations,
                 b.circulations_requested, b.circulation_time_s, b.snapshots, b.interval_s,
                 b.slab_half_width_m);
  }
  return out;
}

}  // namespace dem
