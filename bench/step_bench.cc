// dem_step_bench: throughput and memory of the engine's step on a settled tumbler bed, for the
// scaling table of bench/RESULTS.md (issue 4). One configuration per process, so that the peak
// memory it reports is that configuration's alone.
//
//   dem_step_bench --d 0.001 --roughness 0.0005 --threads 2 --steps 400 --cache DIR
//   (--theta: wall angle of a cached state made elsewhere, e.g. from a job's /particles;
//    --spin-up S: first rotate the settled bed for S seconds at tc/10, cached per wall, see SpinUp)
//
// The bed is placed as a job places it (core/scene/bed_placement.h) and settled at the reference
// stiffness (tc = 1e-4 s) but with the coarsest allowed step, tc/10, until it is at rest: the same
// springs, so switching to tc/50 afterwards releases nothing, at a fifth of the settling cost. The
// settled state is cached in DIR (key: d, fill, seed) and shared by the smooth and rough runs and
// by every thread count. The timed world then rotates at 15 rpm at dt = tc/50 (or `--tc`,
// `--dt-fraction`, e.g. the fast preset's 5e-4 s and 10): `--warm-steps` untimed, `--steps` timed.
// Prints one JSON line.
//
// Memory: VmHWM (peak resident set) is reset through /proc/self/clear_refs once the cache is loaded
// and the rough wall generated, so the figure counts what the world allocates for the bed (lists,
// histories, per-thread buffers) and not the wall particles, which are counted apart.
#include <malloc.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "core/engine/rough_wall.h"
#include "core/engine/skin_policy.h"
#include "core/engine/species.h"
#include "core/engine/world.h"
#include "core/scene/bed_placement.h"
#include "core/scene/rough_wall_generator.h"
#include "core/scene/sim_config.h"

namespace {

using dem::Vec3;

struct Args {
  double d = 0.004, fill = 0.3, roughness = 0.0, rpm = 15.0;
  int threads = 1;
  long steps = 2000, warm_steps = 1000;
  double skin_fraction = 0.2;  // the first build's with --adaptive-skin 1
  bool adaptive_skin = false;  // the skin follows the step (core/engine/skin_policy.h)
  double tc = 1e-4;            // collision time of the timed run, s
  double dt_fraction = 50.0;   // steps per collision of the timed run
  double theta = 0.0;          // wall angle of the cached state, rad
  double spin_up = 0.0;        // s of rotation at tc/10 before the timed run (cached)
  int reorder_every = 10;
  std::string cache = ".";
  uint64_t seed = 1;
};

long ReadStatusKb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const size_t n = std::strlen(key);
  while (std::getline(in, line)) {
    if (line.compare(0, n, key) == 0) return std::atol(line.c_str() + n + 1);
  }
  return -1;
}

struct State {
  std::vector<Vec3> x, v;
  std::vector<double> diameter;
  std::vector<Vec3> w;  // empty: at rest (a settled bed)
  double theta = 0.0;   // wall angle, rad
};

bool Load(const std::string& path, State* s) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  uint64_t n = 0;
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  s->x.resize(n);
  s->v.resize(n);
  s->diameter.resize(n);
  in.read(reinterpret_cast<char*>(s->x.data()), static_cast<std::streamsize>(n * sizeof(Vec3)));
  in.read(reinterpret_cast<char*>(s->v.data()), static_cast<std::streamsize>(n * sizeof(Vec3)));
  in.read(reinterpret_cast<char*>(s->diameter.data()),
          static_cast<std::streamsize>(n * sizeof(double)));
  if (!in) return false;
  // A spun-up state goes on with the spins and the wall angle.
  std::vector<Vec3> w(n);
  double theta = 0.0;
  in.read(reinterpret_cast<char*>(w.data()), static_cast<std::streamsize>(n * sizeof(Vec3)));
  in.read(reinterpret_cast<char*>(&theta), sizeof theta);
  if (in) {
    s->w.swap(w);
    s->theta = theta;
  }
  return true;
}

void Save(const std::string& path, const State& s) {
  const std::string tmp = path + ".partial";
  {
    std::ofstream out(tmp, std::ios::binary);
    const uint64_t n = s.x.size();
    out.write(reinterpret_cast<const char*>(&n), sizeof n);
    out.write(reinterpret_cast<const char*>(s.x.data()),
              static_cast<std::streamsize>(n * sizeof(Vec3)));
    out.write(reinterpret_cast<const char*>(s.v.data()),
              static_cast<std::streamsize>(n * sizeof(Vec3)));
    out.write(reinterpret_cast<const char*>(s.diameter.data()),
              static_cast<std::streamsize>(n * sizeof(double)));
    if (!s.w.empty()) {
      out.write(reinterpret_cast<const char*>(s.w.data()),
                static_cast<std::streamsize>(n * sizeof(Vec3)));
      out.write(reinterpret_cast<const char*>(&s.theta), sizeof s.theta);
    }
  }
  std::rename(tmp.c_str(), path.c_str());
}

dem::WorldConfig Config(const Args& a, double tc, double dt_fraction) {
  dem::WorldConfig wc;
  wc.species.collision_time = tc;
  wc.dt = tc / dt_fraction;
  wc.skin = a.skin_fraction * 1.05 * a.d;
  wc.adaptive_skin = a.adaptive_skin;
  wc.threads = a.threads;
  wc.reorder_every = a.reorder_every;
  return wc;
}

// The particles of `world` by id; with `moving`, also their spins and the wall angle.
State Snapshot(const dem::World& world, bool moving) {
  State s;
  const dem::Particles& p = world.particles();
  s.x.resize(p.size());
  s.v.resize(p.size());
  s.diameter.resize(p.size());
  if (moving) s.w.resize(p.size());
  for (size_t k = 0; k < p.size(); ++k) {
    const size_t i = static_cast<size_t>(p.id[k]);
    s.x[i] = p.x[k];
    s.v[i] = p.v[k];
    s.diameter[i] = 2.0 * p.radius[k];
    if (moving) s.w[i] = p.w[k];
  }
  s.theta = world.tumbler_angle();
  return s;
}

State Settle(const Args& a, const dem::SimConfig& c, int64_t n) {
  dem::StatusOr<dem::BedPlacement> placed = dem::PlaceBed(c, n);
  if (!placed.ok()) {
    std::cerr << placed.status().message() << "\n";
    std::exit(2);
  }
  dem::World world(Config(a, 1e-4, 10.0));
  for (size_t k = 0; k < placed->position.size(); ++k)
    world.AddParticle(placed->position[k], Vec3::Zero(), placed->diameter[k]);
  world.SetSmoothWall(c.tumbler_radius);
  const double m = dem::SphereMass(1308.0, a.d);
  const double rest = 1e-3 * m * dem::kGravity * a.d * static_cast<double>(n);
  const double fall = std::sqrt(2.0 * placed->region_height / dem::kGravity);
  const auto t0 = std::chrono::steady_clock::now();
  while (world.time() < 1.0) {
    world.Run(500);
    if (world.time() > fall && world.KineticEnergy() < rest) break;
  }
  std::cerr << "settled " << n << " particles in " << world.time() << " s simulated, "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
            << " s wall\n";
  return Snapshot(world, false);
}

std::shared_ptr<dem::RoughWall> MakeWall(const Args& a, const dem::SimConfig& c, double skin) {
  if (a.roughness <= 0.0) return nullptr;
  return std::make_shared<dem::RoughWall>(
      dem::GenerateRoughWallCentres(c.tumbler_radius + 0.5 * a.roughness, a.roughness,
                                    a.seed ^ 0x9E3779B97F4A7C15ull),
      a.roughness,
      a.adaptive_skin ? dem::SkinPolicy::WidestWallReach(1.05 * a.d, a.roughness)
                      : 0.5 * 1.05 * a.d + 0.5 * a.roughness + skin);
}

// Fills `world` with the particles of `s` inside the tumbler of `a` (its wall, speed and angle).
void Populate(const Args& a, const dem::SimConfig& c, const State& s,
              std::shared_ptr<dem::RoughWall> wall, dem::World* world) {
  for (size_t k = 0; k < s.x.size(); ++k) {
    world->AddParticle(s.x[k], s.v[k], s.diameter[k], s.w.empty() ? Vec3::Zero() : s.w[k]);
  }
  if (wall) {
    world->SetRoughWall(wall, c.tumbler_radius);
  } else {
    world->SetSmoothWall(c.tumbler_radius);
  }
  world->SetTumblerAngularVelocity(a.rpm * 2.0 * dem::kPi / 60.0);
  world->SetTumblerAngle(s.w.empty() ? a.theta : s.theta);
}

// The settled bed rotated for a.spin_up seconds at the coarse step tc/10 (same springs): the
// impulsive start of the wall sends a dilation wave through the bed that halves the contacts for
// some milliseconds, and a timed run from rest would average over it (fewer contacts, faster) for
// a small bed and not for a large one, whose run covers a shorter time.
State SpinUp(const Args& a, const dem::SimConfig& c, const State& settled) {
  const dem::WorldConfig wc = Config(a, 1e-4, 10.0);
  dem::World world(wc);
  Populate(a, c, settled, MakeWall(a, c, wc.skin), &world);
  const auto t0 = std::chrono::steady_clock::now();
  while (world.time() < a.spin_up) world.Run(100);
  std::cerr << "spun up " << settled.x.size() << " particles for " << world.time() << " s, "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
            << " s wall\n";
  return Snapshot(world, true);
}

// --key value pairs; an unknown key ends the program with exit code 2.
Args ParseArgs(int argc, char** argv) {
  Args a;
  for (int k = 1; k + 1 < argc; k += 2) {
    const std::string key = argv[k];
    const char* val = argv[k + 1];
    if (key == "--d") a.d = std::atof(val);
    else if (key == "--fill") a.fill = std::atof(val);
    else if (key == "--roughness") a.roughness = std::atof(val);
    else if (key == "--rpm") a.rpm = std::atof(val);
    else if (key == "--threads") a.threads = std::atoi(val);
    else if (key == "--steps") a.steps = std::atol(val);
    else if (key == "--warm-steps") a.warm_steps = std::atol(val);
    else if (key == "--skin-fraction") a.skin_fraction = std::atof(val);
    else if (key == "--adaptive-skin") a.adaptive_skin = std::atoi(val) != 0;
    else if (key == "--tc") a.tc = std::atof(val);
    else if (key == "--dt-fraction") a.dt_fraction = std::atof(val);
    else if (key == "--theta") a.theta = std::atof(val);
    else if (key == "--spin-up") a.spin_up = std::atof(val);
    else if (key == "--reorder-every") a.reorder_every = std::atoi(val);
    else if (key == "--cache") a.cache = val;
    else if (key == "--seed") a.seed = std::strtoull(val, nullptr, 10);
    else {
      std::cerr << "unknown option " << key << "\n";
      std::exit(2);
    }
  }
  return a;
}

// The settled bed of these arguments (cached), spun up for a.spin_up seconds if asked (cached).
State InitialState(const Args& a, const dem::SimConfig& c, int64_t n) {
  std::ostringstream key;
  key << a.cache << "/bed_d" << a.d << "_f" << a.fill << "_s" << a.seed << ".bin";
  State state;
  if (!Load(key.str(), &state)) {
    state = Settle(a, c, n);
    Save(key.str(), state);
  }
  if (a.spin_up <= 0.0) return state;
  std::ostringstream spun;
  spun << a.cache << "/spun_d" << a.d << "_f" << a.fill << "_s" << a.seed << "_w" << a.roughness
       << "_rpm" << a.rpm << "_t" << a.spin_up << ".bin";
  State moving;
  if (!Load(spun.str(), &moving) || moving.w.empty()) {
    moving = SpinUp(a, c, state);
    Save(spun.str(), moving);
  }
  return moving;
}

// A fingerprint of the final state (positions, velocities and spins by id, bit for bit), to check
// that a change to the engine leaves the trajectory as it was: same arguments, same hash.
uint64_t StateHash(const dem::World& world) {
  const State end = Snapshot(world, true);
  uint64_t hash = 1469598103934665603ull;  // FNV-1a
  for (const std::vector<Vec3>* a3 : {&end.x, &end.v, &end.w}) {
    const auto* bytes = reinterpret_cast<const unsigned char*>(a3->data());
    for (size_t k = 0; k < a3->size() * sizeof(Vec3); ++k)
      hash = (hash ^ bytes[k]) * 1099511628211ull;
  }
  return hash;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = ParseArgs(argc, argv);
  dem::SimConfig c;
  c.d = a.d;
  c.fill = a.fill;
  c.seed = a.seed;
  const int64_t n = dem::BedParticleCount(c);
  State state = InitialState(a, c, n);

  const dem::WorldConfig wc = Config(a, a.tc, a.dt_fraction);
  std::shared_ptr<dem::RoughWall> wall = MakeWall(a, c, wc.skin);
  malloc_trim(0);
  {
    std::ofstream clear("/proc/self/clear_refs");
    clear << "5";
  }
  const long rss0 = ReadStatusKb("VmRSS:");

  dem::World world(wc);
  Populate(a, c, state, wall, &world);
  state = State();
  world.Run(a.warm_steps);
  const int64_t builds0 = world.list_builds();
  const auto t0 = std::chrono::steady_clock::now();
  world.Run(a.steps);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const int64_t builds = world.list_builds() - builds0;
  const long hwm = ReadStatusKb("VmHWM:");

  const auto touching = world.TouchingPairs().size();
  const uint64_t hash = StateHash(world);
  // Unset, libgomp spins after each list build on a core the step needs (demd sets passive).
  const char* policy = std::getenv("OMP_WAIT_POLICY");
  const char* wait_policy = policy != nullptr ? policy : "";
  std::printf(
      "{\"n_bed\": %lld, \"n_wall\": %zu, \"d\": %g, \"roughness\": %g, \"threads\": %d, "
      "\"steps\": %ld, \"seconds\": %.4f, \"particle_steps_per_s\": %.4g, \"list_builds\": %lld, "
      "\"steps_per_build\": %.1f, \"list_pairs_per_particle\": %.3f, "
      "\"contacts_per_particle\": %.3f, \"peak_rss_above_base_bytes_per_particle\": %.1f, "
      "\"max_overlap_ratio\": %.4f, \"skin_at_end\": %.4g, \"simd\": \"%s\", "
      "\"omp_wait_policy\": \"%s\", \"state_hash\": \"%016llx\"}\n",
      static_cast<long long>(n), world.wall_particle_count(), a.d, a.roughness, world.threads(),
      a.steps, secs, static_cast<double>(n) * static_cast<double>(a.steps) / secs,
      static_cast<long long>(builds), builds > 0 ? static_cast<double>(a.steps) / builds : 0.0,
      static_cast<double>(world.neighbor_list().pair_count()) / static_cast<double>(n),
      static_cast<double>(touching) / static_cast<double>(n),
      1024.0 * static_cast<double>(hwm - rss0) / static_cast<double>(n),
      world.TakeMaxOverlapRatio(), world.skin(),
      std::string(SimdLevelName(world.simd_level())).c_str(), wait_policy,
      static_cast<unsigned long long>(hash));
  return 0;
}
