// The memory one job will hold, estimated from its validated SimConfig and particle counts before
// anything is allocated, so that a server can refuse a job that cannot fit (issue 15). It counts
// what RunSimulation and the result writer really allocate, term by term from the code (the
// sizes of the real element types where they are visible), at the job's peak: the World and the
// analyzers, held for the whole run, plus the largest of what comes and goes (a neighbour-list
// rebuild, the result arrays at the end, the build of the scene) and the holes the allocator keeps.
// Upper-ish: 1.05 to 1.24 times the peak resident set above the process's baseline, measured from
// 7,698 to 492,688 bed particles (bench/RESULTS.md, "Memory estimate against peak RSS"). The
// process's own baseline (code, libraries: 17 to 24 MB) is not in it.
#pragma once

#include <cstdint>
#include <string>

#include "core/scene/sim_config.h"

namespace dem {

struct JobMemoryEstimate {
  // Held from the first step to the end of the job.
  int64_t bed_particles_bytes = 0;   // Particles: state, forces, constants, ids
  int64_t wall_particles_bytes = 0;  // RoughWall: the wall centres and their bins
  int64_t neighbor_bytes = 0;        // the pair list (CSR, reach, work, reference positions, cells)
  int64_t contact_history_bytes = 0;  // pair springs and flags; the wall contacts and their springs
  int64_t thread_buffer_bytes = 0;    // per-thread reaction buffers of the pair loop
  int64_t grid_bytes = 0;             // mean-field sums: (D / grid_cell)^3 cells, 5 doubles + count
  int64_t band_bytes = 0;             // band tags, its slab sums and the snapshots kept
  int64_t recirculation_bytes = 0;    // per-particle flowing-layer state
  int64_t near_wall_bytes = 0;        // the wall shell captured for the particle slip
  int64_t frames_bytes = 0;           // the streamed frames an observer keeps (demd's event log)
  // The largest transient on top of the above, and what it is.
  int64_t transient_bytes = 0;
  const char* transient_what = "";
  // Freed blocks that glibc's heap keeps resident: the holes left by the arrays every list rebuild
  // frees and reallocates at slightly different sizes.
  int64_t allocator_bytes = 0;
  int64_t other_bytes = 0;  // fixed: result-writer and checkpoint buffers, code paged in, threads

  // Derived counts, for messages and tests.
  int64_t grid_cells = 0;
  double listed_pairs = 0.0;
  int threads = 1;

  int64_t total_bytes() const;
  // "about 1.2 GB: mean-field grid 800 MB (8.0e6 cells), bed particles 150 MB, ...": the terms
  // above 1% of the total, largest first.
  std::string Describe() const;
};

struct MemoryEstimateOptions {
  // Streamed frames the observer keeps: demd's job queue keeps the last max_events_per_job events
  // (4096 by default), progress reports included; `demd run` keeps none.
  int64_t kept_frames = 4096;
};

// `bed_particles`: BedParticleCount(config); `wall_particles`: EstimatedWallParticleCount(config)
// (0 for a smooth wall). `config` as SpecToConfig returns it: threads and grid_cell resolved (0
// still means every core and 2 d).
JobMemoryEstimate EstimateJobMemory(const SimConfig& config, int64_t bed_particles,
                                    int64_t wall_particles,
                                    const MemoryEstimateOptions& options = {});

}  // namespace dem
