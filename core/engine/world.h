// The engine below RunSimulation: a set of bed particles of one species, optional walls (the
// rotating smooth sphere or rough wall of the tumbler, or both: a rough wall backed by its shell;
// fixed planes for tests), and a time step. It owns the three roles of a step and keeps them apart:
// force compute (pair loop + wall loops, core/engine/force_compute.h and core/engine/walls.h),
// integration (core/engine/integrator.h), and neighbour bookkeeping (core/engine/neighbor_list.h).
// Analyzers (kinetic energy, mean fields, guards) only read particles().
//
// Usage: configure, AddParticle(...) and set walls, then Step() / Run(n). A World holds no global
// state, so several can run at once on different threads; each uses `threads` threads (its own
// ThreadTeam for the step, OpenMP for the list builds). A World is copyable (a copy continues the
// same trajectory with a team of its own; a rough wall's fixed particles are shared).
#pragma once

#include <cassert>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "core/engine/archive.h"
#include "core/engine/force_compute.h"
#include "core/engine/integrator.h"
#include "core/engine/neighbor_list.h"
#include "core/engine/particles.h"
#include "core/engine/rough_wall.h"
#include "core/engine/rough_wall_contacts.h"
#include "core/engine/simd_level.h"
#include "core/engine/species.h"
#include "core/engine/thread_team.h"
#include "core/engine/walls.h"

namespace dem {

struct WorldConfig {
  Species species;
  double dt = 2e-6;                      // s
  Vec3 gravity = Vec3(0.0, 0.0, -9.81);  // m/s^2
  double skin = 0.0;                     // Verlet skin, m; 0 = 0.2 x the largest diameter
  // The skin follows the step: chosen at each list build from the largest displacement per step
  // since the last build (core/engine/skin_policy.h); `skin` is then the first build's.
  bool adaptive_skin = false;
  int threads = 1;
  // SIMD width of the pair loop's law (core/engine/simd_level.h); the same bits at either.
  SimdLevel simd = SimdLevel::kAuto;
  int reorder_every = 10;  // list builds between sorts of the arrays by cell; 0 = never
};

class World {
 public:
  explicit World(const WorldConfig& config);

  // Scene construction. Changing the scene after stepping is allowed; lists are rebuilt.
  size_t AddParticle(const Vec3& x, const Vec3& v, double diameter, const Vec3& w = Vec3::Zero());
  void SetSmoothWall(double radius);
  void SetRoughWall(std::shared_ptr<const RoughWall> wall, double tumbler_radius);
  void AddPlaneWall(const Vec3& point, const Vec3& normal);
  // Angular velocity of the tumbler (smooth or rough wall) about +x, rad/s; the wall angle
  // integrates it from now on.
  void SetTumblerAngularVelocity(double omega) { omega_ = omega; }
  // Sets the wall angle, rad, e.g. to continue a saved state whose rough wall had turned.
  void SetTumblerAngle(double theta) {
    theta_ = theta;
    ready_ = false;
  }
  // Changes the Verlet skin (0 = default; with adaptive_skin, the next build's) and the re-sort
  // interval; lists are rebuilt before the next step, keeping the contact histories and the
  // current forces.
  void SetNeighborParameters(double skin, int reorder_every) {
    config_.skin = skin;
    config_.reorder_every = reorder_every;
    skin_ = 0.0;
    ready_ = false;
  }

  // One step; the state is then that of a whole step (positions, velocities and forces at the
  // same time).
  void Step() { Run(1); }
  // `steps` steps, the same bits as as many Step() calls: between two of them the next step's first
  // half kick and drift run inside this step's force loop, on each share's rows right after their
  // closing kick, while they are in cache (no pass of its own over the particles, one fork and join
  // fewer per step); only the last step ends whole.
  void Run(int64_t steps);

  const Particles& particles() const {
    assert(!drifted_);  // never inside Run
    return p_;
  }
  // For tests that set a state directly; forces and lists are recomputed before the next step.
  Particles& mutable_particles() {
    ready_ = false;
    forces_valid_ = false;
    return p_;
  }

  const WorldConfig& config() const { return config_; }
  double dt() const { return config_.dt; }
  double time() const { return time_; }
  int64_t step_count() const { return steps_; }
  double tumbler_angle() const { return theta_; }
  double tumbler_angular_velocity() const { return omega_; }
  bool friction() const { return friction_; }
  double skin() const { return skin_; }  // the current list's
  int threads() const { return config_.threads; }
  SimdLevel simd_level() const { return pairs_.simd_level(); }  // the level that runs
  const NeighborList& neighbor_list() const { return list_; }
  int64_t list_builds() const { return list_.builds(); }
  size_t wall_particle_count() const { return rough_ ? rough_->wall().size() : 0; }
  const RoughWall* rough_wall() const { return rough_ ? &rough_->wall() : nullptr; }
  // The smooth sphere's radius (a rough wall's backing shell), 0 without one.
  double smooth_wall_radius() const { return smooth_ ? smooth_->radius : 0.0; }

  // Largest overlap ratio (overlap / pair mean diameter; flat walls: / d_i) since the last call.
  double TakeMaxOverlapRatio() {
    const double r = max_overlap_ratio_;
    max_overlap_ratio_ = 0.0;
    return r;
  }

  // Energies (J), for analyzers and tests. Elastic = normal springs + tangential springs of all
  // current contacts; potential = -m g . x.
  double KineticEnergy() const;
  double ElasticEnergy() const;
  double GravitationalEnergy() const;

  // Pairs (i < j, current indices) whose spheres overlap, from the neighbour list (tests compare it
  // with a brute-force search).
  std::vector<std::pair<uint32_t, uint32_t>> TouchingPairs() const;
  // (bed particle, wall particle) pairs of the rough wall that overlap, from its contact lists.
  std::vector<std::pair<uint32_t, uint32_t>> TouchingRoughWallPairs() const {
    return rough_ ? rough_->TouchingPairs(p_, theta_)
                  : std::vector<std::pair<uint32_t, uint32_t>>{};
  }

  // The whole dynamic state (particles with their forces, neighbour list and histories, wall
  // contacts, wall angle, time, step), for checkpoints. Restoring needs a World built for the
  // same scene (same config, walls and particle count, as BuildScene makes it); it then continues
  // the saved trajectory bit for bit at the same thread count, with no list rebuild in between.
  // Only at a step boundary, never inside Step().
  void Visit(Archive& ar);

 private:
  // The fixed skin (WorldConfig::skin, or 0.2 x the largest diameter), and the first build's with
  // adaptive_skin.
  double DefaultSkin() const { return config_.skin > 0.0 ? config_.skin : 0.4 * r_max_; }
  void Prepare();
  // `max_d2`: the largest squared displacement since the last build, when a step asks for the
  // build (the adaptive skin's measurement); < 0 otherwise.
  void Rebuild(double max_d2 = -1.0);
  // One step; `drift_next`: the next step follows at once (Run), so drift it inside this one's
  // force loop.
  template <bool kFriction>
  void StepImpl(bool drift_next);
  // Forces at the current positions; with kKick also the closing half kick of the step, and with
  // `drift_next` the next step's first half kick and drift (their largest squared displacement
  // from the list's reference positions goes to drifted_d2_).
  template <bool kFriction, bool kKick>
  void ComputeForces(bool drift_next = false);

  // The threads of the step, started at the first use and never shared: a copy starts its own, an
  // assignment keeps the threads it has (team() replaces them if the thread count changed).
  struct TeamSlot {
    std::unique_ptr<ThreadTeam> team;
    TeamSlot() = default;
    TeamSlot(const TeamSlot&) {}
    TeamSlot& operator=(const TeamSlot&) { return *this; }
  };
  ThreadTeam& team() {
    if (!team_.team || team_.team->size() != config_.threads)
      team_.team = std::make_unique<ThreadTeam>(config_.threads);
    return *team_.team;
  }

  WorldConfig config_;
  TeamSlot team_;
  bool friction_ = false;
  ContactParams pair_params_, wall_params_;
  double skin_ = 0.0;
  double r_max_ = 0.0;
  Particles p_;
  NeighborList list_;
  PairForceCompute pairs_;
  VelocityVerlet integrator_;
  std::optional<SmoothSphereWall> smooth_;
  std::optional<RoughWallContacts> rough_;
  std::vector<PlaneWall> planes_;
  double omega_ = 0.0;
  double theta_ = 0.0;
  double time_ = 0.0;
  int64_t steps_ = 0;
  int64_t steps_since_build_ = 0;
  bool ready_ = false;         // lists match the scene
  bool forces_valid_ = false;  // p_.f / torque hold the forces of the current state
  double max_overlap_ratio_ = 0.0;
  // Inside Run only: the next step's kick and drift are done, and this is their largest squared
  // displacement.
  bool drifted_ = false;
  double drifted_d2_ = 0.0;
  std::vector<double> share_d2_;  // per share of the force loop, reduced into drifted_d2_
};

}  // namespace dem
