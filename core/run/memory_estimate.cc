// EstimateJobMemory: each term follows the code that allocates it (named in the comments). Counts
// that only a run knows (listed pairs, the wall shell) come from the packing and the skin, and
// from measurements in bench/RESULTS.md.
#include "core/run/memory_estimate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/analysis/band_tracker.h"
#include "core/analysis/field_analysis.h"
#include "core/analysis/mean_fields.h"
#include "core/engine/neighbor_list.h"
#include "core/engine/particles.h"
#include "core/engine/skin_policy.h"
#include "core/engine/walls.h"
#include "core/run/run_simulation.h"
#include "core/run/sampling.h"
#include "core/run/step_driver.h"
#include "core/scene/protocol.h"
#include "core/scene/scene_builder.h"

namespace dem {
namespace {

// Bytes of one element of a vector type (decltype of a real member where it is public).
template <class Vector>
constexpr int64_t kElem = sizeof(typename std::remove_cvref_t<Vector>::value_type);

constexpr int64_t kVec3 = sizeof(Vec3);
constexpr int64_t kU32 = sizeof(uint32_t);

// Particles per d^2 of wetted wall within a skin of contact (the wall candidates) and within 1.5
// radii (the near-wall captures): the first layer (a hexagonal monolayer has 1.15 per d^2);
// measured 0.87 to 0.98 on settled 4 and 2 mm beds and a falling 1 mm bed.
constexpr double kWallShellPerArea = 1.0;
constexpr double kNearWallPerArea = 1.0;
// glibc's malloc maps blocks above its mmap ceiling (DEFAULT_MMAP_THRESHOLD_MAX, 32 MiB; the
// dynamic threshold below it rises to the largest block freed) and unmaps them when freed; smaller
// ones come from its heaps, where a freed block stays resident until reused. A list rebuild frees
// and reallocates the same arrays every few dozen steps at slightly different sizes, so the heaps
// collect holes: the resident set above the live heap at the peak was 0.8 (492,688 particles) to
// 1.5 (61,586, settled) times the rebuild's arrays below the ceiling (bench/RESULTS.md).
constexpr int64_t kMmapCeiling = int64_t{32} << 20;
constexpr double kHolesPerRebuildChurn = 1.5;
// What the job adds whatever its size: the result writer's and the checkpoint's HDF5 buffers
// (chunks, deflate, metadata cache), the engine's and HDF5's code paged in, allocator arenas and
// the stacks of the World's extra threads.
constexpr int64_t kFixedBytes = int64_t{5} << 20;
constexpr int64_t kPerExtraThreadBytes = int64_t{1} << 20;
// A streamed frame kept as a dem.v1.JobEvent: its three float slices plus the message.
constexpr int64_t kFrameMessageBytes = 256;

int64_t Cube(int64_t n) { return n * n * n; }

struct Term {
  const char* name;
  int64_t bytes;
};

std::string Bytes(double b) {
  char buf[32];
  const char* unit[] = {"B", "kB", "MB", "GB", "TB", "PB"};
  int k = 0;
  while (b >= 1000.0 && k < 5) {
    b /= 1000.0;
    ++k;
  }
  std::snprintf(buf, sizeof buf, b < 10.0 && k > 0 ? "%.1f %s" : "%.0f %s", b, unit[k]);
  return buf;
}

}  // namespace

int64_t JobMemoryEstimate::total_bytes() const {
  return bed_particles_bytes + wall_particles_bytes + neighbor_bytes + contact_history_bytes +
         thread_buffer_bytes + grid_bytes + band_bytes + recirculation_bytes + near_wall_bytes +
         frames_bytes + transient_bytes + allocator_bytes + other_bytes;
}

std::string JobMemoryEstimate::Describe() const {
  std::vector<Term> terms = {{"bed particles", bed_particles_bytes},
                             {"wall particles", wall_particles_bytes},
                             {"neighbour list", neighbor_bytes},
                             {"contact histories", contact_history_bytes},
                             {"thread buffers", thread_buffer_bytes},
                             {"mean-field grid", grid_bytes},
                             {"band", band_bytes},
                             {"recirculation", recirculation_bytes},
                             {"near-wall captures", near_wall_bytes},
                             {"kept frames", frames_bytes},
                             {"transient", transient_bytes},
                             {"allocator holes", allocator_bytes},
                             {"fixed", other_bytes}};
  std::stable_sort(terms.begin(), terms.end(),
                   [](const Term& a, const Term& b) { return a.bytes > b.bytes; });
  const int64_t total = total_bytes();
  std::string s = "about " + Bytes(static_cast<double>(total)) + ":";
  bool first = true;
  for (const Term& t : terms) {
    if (t.bytes <= 0 || 100 * t.bytes < total) continue;
    s += first ? " " : ", ";
    first = false;
    s += std::string(t.name) + " " + Bytes(static_cast<double>(t.bytes));
    if (t.name == std::string("mean-field grid")) {
      char cells[48];
      std::snprintf(cells, sizeof cells, " (%.3g cells)", static_cast<double>(grid_cells));
      s += cells;
    } else if (t.name == std::string("transient")) {
      s += std::string(" (") + transient_what + ")";
    }
  }
  return s;
}

JobMemoryEstimate EstimateJobMemory(const SimConfig& c, int64_t bed_particles,
                                    int64_t wall_particles, const MemoryEstimateOptions& options) {
  JobMemoryEstimate e;
  const OutputConfig& o = c.outputs;
  const int64_t n = std::max<int64_t>(0, bed_particles);
  const int64_t w = std::max<int64_t>(0, wall_particles);
  const double r = c.tumbler_radius;
  const double d_max = (1.0 + c.polydispersity) * c.d;
  // The list chooses its skin as it goes (core/engine/skin_policy.h): the widest for what grows
  // with it, the narrowest for the cells of its grid.
  const double skin = SkinPolicy::kMaxFraction * d_max;
  const double narrowest_skin = SkinPolicy::kMinFraction * d_max;
  const bool friction = c.friction > 0.0 || c.wall_friction > 0.0;  // World keeps histories
  const bool rough = c.roughness > 0.0 && w > 0;
  const int threads = JobThreads(c, n);
  e.threads = threads;

  // The wetted wall and the shells of particles near it.
  // The wetted wall of a bed at rest: the cap of height R (1 + z_s / R), area 2 pi R^2 (1 + z_s /
  // R).
  const double wetted = 2.0 * kPi * r * r * (1.0 + FillSurfaceHeight(c.fill));
  const int64_t shell =
      std::min<int64_t>(n, std::llround(kWallShellPerArea * wetted / (c.d * c.d)));
  const int64_t near_shell =
      std::min<int64_t>(n, std::llround(kNearWallPerArea * wetted / (c.d * c.d)));

  // Particles (core/engine/particles.h): every array is N long.
  const int64_t per_particle =
      kElem<decltype(Particles::x)> + kElem<decltype(Particles::v)> +
      kElem<decltype(Particles::w)> + kElem<decltype(Particles::f)> +
      kElem<decltype(Particles::torque)> + kElem<decltype(Particles::radius)> +
      kElem<decltype(Particles::mass)> + kElem<decltype(Particles::inv_mass)> +
      kElem<decltype(Particles::inv_inertia)> + kElem<decltype(Particles::id)>;
  e.bed_particles_bytes = n * per_particle;

  // NeighborList: start_, reach_, work_ (N + 1), x_ref_ (N); per listed pair j_, and with
  // friction zeta_ and touching_; its CellGrid over the bed's box (at most the tumbler's, at most
  // 1024 cells a side) of edge 2 r_max + skin.
  const double pairs =
      (SkinPolicy::kPairsAtZeroSkin + SkinPolicy::kPairsPerSkin * SkinPolicy::kMaxFraction) * n;
  e.listed_pairs = pairs;
  const int64_t p = std::llround(pairs);
  const int64_t side =
      std::min<int64_t>(1024, static_cast<int64_t>(2.0 * r / (d_max + narrowest_skin)) + 1);
  const int64_t list_cells = Cube(side);
  const int64_t grid_bytes =
      (list_cells + 1) * kElem<decltype(CellGrid::cell_start)> +
      n * (kElem<decltype(CellGrid::order)> + kElem<decltype(CellGrid::cell_of)>);
  const int64_t per_row = kElem<decltype(NeighborList::start_)> +
                          kElem<decltype(NeighborList::reach_)> +
                          kElem<decltype(NeighborList::work_)>;
  e.neighbor_bytes =
      (n + 1) * per_row + n * kVec3 + p * kElem<decltype(NeighborList::j_)> + grid_bytes;
  const int64_t pair_history =
      friction ? kElem<decltype(NeighborList::zeta_)> + kElem<decltype(NeighborList::touching_)>
               : 0;
  e.contact_history_bytes = p * pair_history;

  // Walls. Smooth (SmoothSphereWall): a spring per bed particle, the shell's candidates. Rough
  // (RoughWall, RoughWallContacts): the centres binned in at most ~8 cells per wall particle; per
  // shell particle its index, tumbler-frame position and candidate wall spheres (those within
  // r + r_w + skin of a bed particle sitting in a hollow of three), each with a spring.
  int64_t wall_candidates = 0, wall_cells = 0;
  if (rough) {
    const double dw = c.roughness;
    const double rc = r + 0.5 * dw;
    const double span = 2.0 * rc;
    const double query = 0.5 * d_max + 0.5 * dw + skin;
    const double max_cells =
        std::max(1.0, std::floor(std::cbrt(8.0 * static_cast<double>(w) + 64)));
    const double cell = std::max(query * (1.0 + 1e-9), span / (max_cells - 0.5));
    wall_cells = Cube(static_cast<int64_t>(std::floor(span / cell)) + 1);
    e.wall_particles_bytes = w * (kVec3 + kU32) + (wall_cells + 1) * kU32;
    const double sigma = static_cast<double>(w) / (4.0 * kPi * rc * rc);
    const double reach = 0.5 * c.d + 0.5 * dw;
    const double h2 = std::max(0.0, reach * reach - dw * dw / 3.0);
    const double q = 0.5 * d_max + 0.5 * dw + skin;
    const double per_shell = std::max(1.0, sigma * kPi * (q * q - h2));
    wall_candidates = std::llround(per_shell * static_cast<double>(shell));
    e.contact_history_bytes +=
        shell * (kU32 + kVec3) + (n + 1) * kU32 + wall_candidates * (kU32 + (friction ? kVec3 : 0));
    // The backing shell behind the wall spheres (a SmoothSphereWall: a spring per bed particle;
    // its candidates are only the few particles behind the layer), and the wall layer's copy in
    // the result (/wall: a position and a diameter per wall sphere).
    e.contact_history_bytes += n * kElem<decltype(SmoothSphereWall::zeta)>;
    e.wall_particles_bytes += w * (kVec3 + static_cast<int64_t>(sizeof(double)));
  } else {
    e.contact_history_bytes += n * kElem<decltype(SmoothSphereWall::zeta)> +
                               shell * kElem<decltype(SmoothSphereWall::candidates)>;
  }

  // PairForceCompute: with more than one thread, every thread's reaction buffer is N forces (and
  // N torques with friction).
  if (threads > 1) e.thread_buffer_bytes = threads * n * (kVec3 + (friction ? kVec3 : 0));

  // The sampling window (SamplingAnalyzers).
  const double period = 2.0 * kPi / c.omega();
  const int64_t sample_steps = std::llround(c.sample_revolutions * period / c.dt());
  const double window = static_cast<double>(sample_steps) * c.dt();
  const double cell = o.grid_cell > 0.0 ? o.grid_cell : 2.0 * c.d;
  const int64_t grid_n = 2 * static_cast<int64_t>(GridHalfCells(r, cell)) + 1;
  const int64_t cells = Cube(grid_n);
  const int64_t slice = grid_n * grid_n;
  // MeanFieldAccumulator: mass, momentum (3), volume, as doubles, and a count; its Result, made
  // for every frame and once at the end (kept in RunOutput while the file is written).
  const int64_t field_result =
      cells * (kElem<decltype(MeanFields::velocity)> * 3 + kElem<decltype(MeanFields::compacity)> +
               kElem<decltype(MeanFields::samples)> + kElem<decltype(MeanFields::valid)>);
  int64_t frame_transient = 0;
  if (o.mean_fields) {
    e.grid_cells = cells;
    e.grid_bytes = cells * (5 * sizeof(double) + sizeof(int64_t));
    frame_transient = field_result + 3 * slice * kElem<decltype(FieldFrame::slice_vy)>;
    if (o.frame_interval > 0.0 && options.kept_frames > 0) {
      const int64_t frames = static_cast<int64_t>(std::floor(window / o.frame_interval)) + 1;
      e.frames_bytes = std::min(frames, options.kept_frames) *
                       (3 * slice * kElem<decltype(FieldFrame::slice_vy)> + kFrameMessageBytes);
    }
  }
  // RecirculationTracker: in_layer, last_entry, exit, interval_sum (doubles), intervals and
  // entries (int32).
  if (o.recirculation) e.recirculation_bytes = n * (1 + 3 * sizeof(double) + 2 * sizeof(int32_t));
  // BandTracker: a tag per particle, the slab sums (doubles) and the closed snapshots (floats) up
  // to the horizon; a checkpoint copies the snapshots into one array.
  int64_t band_copy = 0, band_result = 0;
  if (o.band && o.recirculation) {
    const BandOptions bo = BandOptionsOf(c);
    const double interval = BandTracker::SnapshotInterval(static_cast<int>(grid_n), bo);
    const int64_t kept =
        static_cast<int64_t>(std::floor(std::min(window, bo.horizon_s) / interval)) + 1;
    e.band_bytes = n + slice * static_cast<int64_t>(sizeof(double)) +
                   kept * (slice * static_cast<int64_t>(sizeof(float)) + 32);
    band_copy = kept * (slice * static_cast<int64_t>(sizeof(float)) + 8);
    band_result = 2 * slice * static_cast<int64_t>(sizeof(float));
  }
  // NearWallSnapshots: the shell within 1.5 radii of the wall (position, velocity, radius) at
  // every near_wall_every-th guard check, as SamplingAnalyzers spreads them.
  if (o.mean_fields && o.wall_profiles) {
    const int64_t checks = std::max<int64_t>(1, sample_steps / kGuardInterval);
    const int64_t every = (checks + kNearWallSnapshots - 1) / kNearWallSnapshots;
    const int64_t seen = (sample_steps + kGuardInterval - 1) / kGuardInterval;
    const int64_t captures = std::max<int64_t>(1, (seen + every - 1) / every);
    e.near_wall_bytes = captures * near_shell * 7 * static_cast<int64_t>(sizeof(double));
  }

  const int64_t held = e.bed_particles_bytes + e.wall_particles_bytes + e.neighbor_bytes +
                       e.contact_history_bytes + e.thread_buffer_bytes + e.grid_bytes +
                       e.band_bytes + e.recirculation_bytes + e.near_wall_bytes + e.frames_bytes;

  // Transients, the largest counted.
  auto consider = [&](int64_t bytes, const char* what) {
    if (bytes > e.transient_bytes) {
      e.transient_bytes = bytes;
      e.transient_what = what;
    }
  };
  // World::Rebuild. With friction NeighborList::Build keeps the old list (start, j, zeta) until
  // the new one has inherited its springs, beside the per-thread rows (j) and two counts per
  // particle; the re-sort holds a second CellGrid, the order and one permuted array;
  // RoughWallContacts::Build the old candidates with their springs and the per-thread rows.
  const int64_t list_rebuild =
      2 * n * kU32 + p * kU32 + (friction ? (n + 1) * kU32 + p * (kU32 + kVec3) : 0);
  const int64_t resort = grid_bytes + n * kU32 + n * kVec3;
  int64_t wall_rebuild = 0;
  if (rough)
    wall_rebuild = (n + 1) * kU32 + n * kU32 + 2 * wall_candidates * kU32 + shell * (kU32 + kVec3) +
                   (friction ? wall_candidates * kVec3 : 0);
  consider(std::max({list_rebuild, resort, wall_rebuild}), "neighbour-list rebuild");
  // The arrays a rebuild allocates and frees, those under the mmap ceiling: the list's start, j and
  // springs, the two counts, the per-thread rows, the re-sort's grid, order and permuted array, the
  // wall candidates' start, indices and springs, the extra row work.
  int64_t churn = 0;
  for (int64_t block :
       {(n + 1) * kU32, p * kU32, friction ? p * kVec3 : 0, n * kU32, n * kU32, p * kU32 / threads,
        (list_cells + 1) * kU32, 2 * n * kU32, n * kU32, n * kVec3, rough ? (n + 1) * kU32 : 0,
        wall_candidates * kU32, rough && friction ? wall_candidates * kVec3 : 0, n * kU32}) {
    if (block < kMmapCeiling) churn += block;
  }
  e.allocator_bytes = std::llround(kHolesPerRebuildChurn * static_cast<double>(churn));
  consider(frame_transient, "mean-field copy of a frame");
  consider(band_copy, "band snapshots copied into a checkpoint");
  // The end (JobRun::Finish, then the result file): /particles in insertion order (position,
  // velocity, spin, diameter), the fields' Result, the band's two snapshots, the trajectories
  // (points a tenth of a cell apart over about twice the tumbler's circumference, grown by
  // doubling, and flattened once more for the file).
  int64_t finish = band_result;
  if (o.final_particles)
    finish +=
        n *
        (kElem<decltype(RunOutput::position)> * 3 + kElem<decltype(RunOutput::velocity)> * 3 +
         kElem<decltype(RunOutput::angular_velocity)> * 3 + kElem<decltype(RunOutput::diameter)>);
  if (o.mean_fields) {
    finish += field_result;
    if (o.trajectories) {
      const TrajectoryOptions to;
      const double points = std::min<double>(static_cast<double>(to.max_steps),
                                             4.0 * kPi * r / (to.step_cells * cell));
      finish += std::llround(static_cast<double>(o.trajectory_seeds_x.size()) * points *
                             (2 * kVec3 + 2 * static_cast<int64_t>(sizeof(double))));
    }
  }
  consider(finish, "result arrays at the end");
  // BuildScene: the placement (positions, diameters, a link per particle, a cell head per d_max^3
  // of the tumbler's cube), the Particles filled from it, and the rough wall: its generation sorts
  // the centres by cell (keys, indices and a sorted copy beside them), RoughWall bins them (a cell
  // per centre on the way).
  const int64_t g = static_cast<int64_t>(std::ceil(2.0 * r / d_max)) + 1;
  const int64_t placement = n * (kVec3 + sizeof(double) + sizeof(int32_t)) +
                            Cube(g) * static_cast<int64_t>(sizeof(int32_t));
  int64_t wall_build = 0;
  if (rough) {
    const int64_t generate = w * (2 * kVec3 + sizeof(uint64_t) + kU32 + 1);
    const int64_t bin = w * (kVec3 + sizeof(size_t) + kU32) + (wall_cells + 1) * kU32;
    wall_build = std::max(generate, bin);
  }
  consider(e.bed_particles_bytes + placement + wall_build - held, "placing the bed and the wall");

  e.other_bytes = kFixedBytes + (threads - 1) * kPerExtraThreadBytes;
  return e;
}

}  // namespace dem
