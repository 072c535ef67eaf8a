// The whole protocol of one job: place, settle, rotate (warm-up), sample, and return what the
// result file stores. The worker thread of demd and `demd run` both call RunSimulation; it knows
// nothing of gRPC or HDF5.
#pragma once

#include <cstdint>
#include <vector>

#include "common/status.h"
#include "core/analysis/mean_fields.h"
#include "core/analysis/observables.h"
#include "core/engine/archive.h"
#include "core/scene/scene_builder.h"
#include "core/scene/sim_config.h"

namespace dem {

enum class RunPhase { kSettling = 1, kWarmup = 2, kSampling = 3 };

struct RunProgress {
  RunPhase phase = RunPhase::kSettling;
  int64_t step = 0;
  int64_t total_steps = 0;  // estimate; settling counted at its upper bound
  double simulated_time_s = 0.0;
  double wall_time_s = 0.0;
  double particle_steps_per_second = 0.0;  // over the last reporting interval
  double kinetic_energy_j = 0.0;
  double max_overlap_ratio = 0.0;  // since the last report
  double revolutions = 0.0;        // since rotation started
};

// The complete state of a running job at a guard-check boundary (the World, the protocol's
// position and counters, every analyzer's sums), as a checkpoint writer sees it: Visit it with a
// saving Archive (core/engine/archive.h). Passing a restoring Archive with the same fields to
// RunSimulation continues the job bit for bit (docs/checkpoints.md).
class RunState {
 public:
  virtual ~RunState() = default;
  virtual void Visit(Archive& ar) = 0;
  virtual RunPhase phase() const = 0;
  // True at the very start of phase(): the warm-up's start is the settled bed, which jobs that
  // differ only in rpm or window can share.
  virtual bool at_phase_start() const = 0;
  virtual int64_t step() const = 0;
  virtual double time() const = 0;
};

// Implemented by the caller; called on the simulating thread.
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  // About once per wall-clock second (and at each phase change).
  virtual void OnProgress(const RunProgress& progress) = 0;
  virtual void OnFrame(const FieldFrame& frame) {}
  // Polled every guard interval (a few hundred steps), after CheckpointDue; true stops the run
  // with kCancelled, saving nothing (a cancellation; a stop that saves is DrainRequested).
  virtual bool StopRequested() { return false; }
  // Polled every guard interval; true has OnCheckpoint called at once.
  virtual bool CheckpointDue() { return false; }
  // Polled after every step: true saves the state at once (OnCheckpoint) and stops the run with
  // kCancelled, without waiting for the guard interval (hundreds of steps, tens of seconds on a
  // large bed). The resumed run goes on from that very step.
  virtual bool DrainRequested() { return false; }
  // The job's state to save: after CheckpointDue() returned true, at each phase change, and once
  // the sampling is complete (before the result is built). Nothing has to be saved.
  virtual void OnCheckpoint(RunState& state) {}
};

struct RunOutput {
  // /summary
  int64_t particle_count = 0;
  int64_t wall_particle_count = 0;
  int64_t steps = 0;
  double simulated_time_s = 0.0;
  double wall_time_s = 0.0;
  double particle_steps_per_second = 0.0;  // bed particles x steps / wall time, sampling phase
  double max_overlap_ratio = 0.0;          // over the whole run
  double kinetic_energy_j = 0.0;           // mean over the sampling window
  double max_kinetic_energy_j = 0.0;       // largest at a guard check once rotating
  double max_centre_radius_m = 0.0;        // farthest particle centre from the tumbler centre, m
  // A head-on collision integrated at the job's dt (core/run/collision_probe.h): how well the time
  // step resolves the contact law's e and tc.
  double numerical_restitution = 0.0;      // mean over the contact phases
  double numerical_restitution_max = 0.0;  // largest over them (the guard refuses >= 1)
  double numerical_collision_time_s = 0.0;
  double settle_time_s = 0.0;  // simulated time spent settling
  // Settling ended at settle_time (its cap) before the bed was found at rest, so the rotation
  // started on a bed still moving; and whether the bed was placed on the lattice fallback.
  bool settle_capped = false;
  bool lattice_placement = false;
  int64_t list_builds = 0;    // neighbour-list builds over the whole run
  double final_skin_m = 0.0;  // the list's Verlet skin at the end (it follows the step)
  int threads = 1;
  // Derived constants actually used (logged and stored for provenance)
  double dt = 0.0;
  double kn_nominal = 0.0;  // k_n of a pair of two nominal particles, N/m
  double gamma_n = 0.0;     // -ln(e)/tc, 1/s
  // /particles at the end of the run (empty unless outputs.final_particles); flat N x 3, m and m/s,
  // rows in id order, particle_id the engine's id of each row
  std::vector<double> position, velocity, angular_velocity;
  std::vector<double> diameter;
  std::vector<int64_t> particle_id;
  // /wall (rough walls): the wall spheres in the wall's own frame (flat W x 3, m; turned by
  // wall_angle_rad about +x they are in the frame of /particles), their diameters, the backing
  // shell, and the widest hole of the layer (core/scene/wall_holes.h) against the smallest bed
  // particle.
  std::vector<double> wall_position, wall_diameter;
  double wall_angle_rad = 0.0;  // at the end of the run
  double backing_shell_radius_m = 0.0;
  double wall_largest_hole_m = 0.0;  // diameter of the largest sphere the layer lets through
  double wall_largest_hole_position[3] = {0.0, 0.0, 0.0};  // its centre, wall frame, m
  double bed_smallest_diameter_m = 0.0;
  int64_t particles_behind_wall = 0;  // bed centres beyond the wall's mid-surface at the end
  // /fields (empty unless outputs.mean_fields)
  MeanFields fields;
  // Derived at the end of sampling from `fields` (and the particles, for recirculation and the
  // particle slip), only what outputs asks for: /summary, /trajectories, /topography, /profiles.
  Observables observables;
};

// The World's thread count for a job of `bed_particles`: config.threads (0: every core), but no
// more than one per ~2,000 particles.
int JobThreads(const SimConfig& config, int64_t bed_particles);

// Runs the whole job. Errors: kCancelled when the observer asked to stop; kAborted when a stability
// guard fired (the message names the cause and the step); kInvalidArgument only for a config that
// bypassed validation.
// `resume`, if given, is a restoring Archive over a checkpoint of this same config (as
// OnCheckpoint saved it): the run continues from there. Errors as above, and kInvalidArgument
// when the checkpoint does not fit the config or is damaged (its message says which field).
StatusOr<RunOutput> RunSimulation(const SimConfig& config, RunObserver* observer,
                                  Archive* resume = nullptr);

// The same on `scene`, which BuildScene made for `config` (or a copy of such a scene: a World is
// copyable), for callers that run one scene many times without building it each time (the
// checkpoint fuzzer; a rough wall takes seconds to generate there).
StatusOr<RunOutput> RunSimulation(const SimConfig& config, Scene scene, RunObserver* observer,
                                  Archive* resume = nullptr);

}  // namespace dem
