// The renewal estimate of the recirculation time (core/analysis/recirculation.h) against a
// synthetic renewal process of known mean cycle time, over windows of several lengths: it finds the
// truth at every window, where the former complete-trips estimate is biased low at short windows.
// And the tracker's checkpoint (Visit): a run saved half-way and resumed gives the same result, bit
// for bit.
#include "core/analysis/recirculation.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/scene/sim_config.h"

namespace dem {
namespace {

using V3 = Eigen::Vector3d;

constexpr double kPeriod = 4.0;  // s per revolution (15 rpm)
constexpr double kOmega = 2.0 * kPi / kPeriod;
constexpr double kR = 0.07;     // omega R = 0.11 m/s: enter above 0.055, leave below 0.0275
constexpr double kDt = 0.01;    // s between observations
constexpr double kLayer = 0.3;  // s in the layer at the start of each cycle
constexpr double kMinCycle = 1.0, kMaxCycle = 3.0;  // cycle times uniform: mean 2.0 s
constexpr double kMeanCycle = 0.5 * (kMinCycle + kMaxCycle);

// Uniform on [0, 1) from the generator's bits (std:: distributions differ between libraries).
double Uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// n particles, each an independent renewal process: cycles of uniform length in [kMinCycle,
// kMaxCycle], the first kLayer of each in the flowing layer (0.3 m/s relative to the solid body,
// with a 20 ms dip to rest in its middle that is no trip through the bed), the rest in the bed at
// rest relative to the solid body. Started 60 s before t = 0, so at t = 0 the process is
// stationary.
class SyntheticBed {
 public:
  SyntheticBed(int n, uint64_t seed) : rng_(seed) {
    for (int i = 0; i < n; ++i) {
      const double a = 2.0 * kPi * Uniform(rng_);
      p_.Add(V3(0.01 * std::cos(a), 0.05 * std::cos(a), 0.05 * std::sin(a)), V3::Zero(), V3::Zero(),
             0.004, 1000.0);
      double start = -60.0 * (1.0 + Uniform(rng_));  // a random phase, long before the window
      double length = Cycle();
      while (start + length <= -kDt) {
        start += length;
        length = Cycle();
      }
      start_.push_back(start);
      length_.push_back(length);
    }
  }

  // The particles at time t (t increasing from call to call).
  const Particles& At(double t) {
    for (size_t k = 0; k < p_.size(); ++k) {
      while (t >= start_[k] + length_[k]) {
        start_[k] += length_[k];
        length_[k] = Cycle();
      }
      const double age = t - start_[k];
      const bool dip = age >= 0.5 * kLayer && age < 0.5 * kLayer + 0.02;
      const double extra = age < kLayer && !dip ? 0.3 : 0.0;
      const V3& x = p_.x[k];
      p_.v[k] = kOmega * V3(0.0, -x.z(), x.y()) + V3(0.0, -extra, 0.0);
    }
    return p_;
  }

 private:
  double Cycle() { return kMinCycle + (kMaxCycle - kMinCycle) * Uniform(rng_); }

  std::mt19937_64 rng_;
  Particles p_;
  std::vector<double> start_, length_;  // current cycle of each particle
};

// Windows of 0.5, 1 and 2 revolutions (2, 4 and 8 s) over the same synthetic bed, observed from
// t = 0: the renewal estimate within 4 standard errors and 4% of the 2.0 s mean cycle at every
// window, its standard error of the right size; the complete-trips mean biased low, most at 0.5
// revolution (only cycles shorter than the window can be complete there).
TEST(RecirculationRenewalTest, UnbiasedAtEveryWindowWhereCompleteTripsAreBiasedLow) {
  constexpr int kParticles = 4000;
  const std::vector<double> revolutions = {0.5, 1.0, 2.0};
  std::vector<RecirculationTracker> trackers(revolutions.size(), RecirculationTracker(kOmega, kR));
  SyntheticBed bed(kParticles, 18);
  const int steps = static_cast<int>(std::lround(revolutions.back() * kPeriod / kDt));
  for (int s = 0; s <= steps; ++s) {
    const double t = s * kDt;
    const Particles& p = bed.At(t);
    for (size_t w = 0; w < revolutions.size(); ++w)
      if (t <= revolutions[w] * kPeriod + 1e-9) trackers[w].Observe(p, t);
  }
  std::vector<Recirculation> r;
  for (const RecirculationTracker& t : trackers) r.push_back(t.Result());
  for (size_t w = 0; w < revolutions.size(); ++w) {
    SCOPED_TRACE("window " + std::to_string(revolutions[w]) + " rev");
    const Recirculation& x = r[w];
    EXPECT_EQ(x.particles, kParticles);
    // W starts 0.1 revolution (0.4 s) into the window, at an observation.
    EXPECT_NEAR(x.window_s, revolutions[w] * kPeriod - 0.4, 1e-9);
    EXPECT_NEAR(x.time_s, kMeanCycle, 0.04 * kMeanCycle);
    EXPECT_LT(std::abs(x.time_s - kMeanCycle), 4.0 * x.time_se_s);
    // Entry counts of independent renewal processes: a relative error of about
    // sqrt(N Var n) / E, between 0.2% and 3% here (1% at 0.5 revolution, 0.3% at 2).
    EXPECT_GT(x.time_se_s, 0.002 * kMeanCycle);
    EXPECT_LT(x.time_se_s, 0.03 * kMeanCycle);
    std::printf(
        "window %.1f rev: renewal %.4f +- %.4f s (%lld entries, %lld particles entered), "
        "complete trips %.4f s (%lld particles); truth %.4f s\n",
        revolutions[w], x.time_s, x.time_se_s, static_cast<long long>(x.entries),
        static_cast<long long>(x.particles_entered), x.complete_trips_time_s,
        static_cast<long long>(x.complete_trips_particles), kMeanCycle);
  }
  // The former estimate: far below the truth with the 0.5 revolution window (cycles of 1-2 s
  // only: 1.32 s), still below it with 1 revolution (a cycle has to fit into the window to count:
  // 1.91 s), growing with the window (2.00 s with 2 revolutions, every particle entering about 4
  // times).
  EXPECT_LT(r[0].complete_trips_time_s, 0.8 * kMeanCycle);
  EXPECT_LT(r[1].complete_trips_time_s, 0.97 * kMeanCycle);
  EXPECT_LT(r[0].complete_trips_time_s, r[1].complete_trips_time_s);
  EXPECT_LT(r[1].complete_trips_time_s, r[2].complete_trips_time_s);
  // The renewal estimates agree with one another within their noise, the former ones do not.
  const double spread = std::abs(r[0].time_s - r[2].time_s);
  EXPECT_LT(spread, 3.0 * std::hypot(r[0].time_se_s, r[2].time_se_s));
}

TEST(RecirculationRenewalTest, WindowShorterThanTheSettlingInGivesNaN) {
  RecirculationTracker tracker(kOmega, kR);
  SyntheticBed bed(100, 1);
  for (int s = 0; s < 30; ++s) tracker.Observe(bed.At(s * kDt), s * kDt);  // 0.29 s < 0.4 s
  const Recirculation r = tracker.Result();
  EXPECT_TRUE(std::isnan(r.time_s));
  EXPECT_TRUE(std::isnan(r.time_se_s));
  EXPECT_EQ(r.entries, 0);
  EXPECT_EQ(r.particles, 100);
}

// An Archive in memory: fields by their path, as the HDF5 checkpoint stores them.
class MemoryArchive : public Archive {
 public:
  bool loading() const override { return loading_; }
  void set_loading(bool loading) { loading_ = loading; }
  void BeginGroup(const char* name) override { prefix_ += std::string(name) + "/"; }
  void EndGroup() override {
    prefix_.pop_back();
    prefix_.erase(prefix_.rfind('/') + 1);
  }
  void Field(const char* name, double& v) override { Bytes(name, &v, sizeof v, 1); }
  void Field(const char* name, int64_t& v) override { Bytes(name, &v, sizeof v, 1); }
  void Field(const char* name, std::vector<double>& v) override { Vector(name, v); }
  void Field(const char* name, std::vector<float>& v) override { Vector(name, v); }
  void Field(const char* name, std::vector<Eigen::Vector3d>& v) override { Vector(name, v); }
  void Field(const char* name, std::vector<uint8_t>& v) override { Vector(name, v); }
  void Field(const char* name, std::vector<int32_t>& v) override { Vector(name, v); }
  void Field(const char* name, std::vector<uint32_t>& v) override { Vector(name, v); }
  void Field(const char* name, std::vector<int64_t>& v) override { Vector(name, v); }
  void Field(const char* name, std::vector<uint64_t>& v) override { Vector(name, v); }
  size_t fields() const { return data_.size(); }

 private:
  void Bytes(const char* name, void* v, size_t size, size_t count) {
    const std::string key = prefix_ + name;
    if (!loading_) {
      data_[key].assign(static_cast<const char*>(v), static_cast<const char*>(v) + size * count);
      return;
    }
    auto it = data_.find(key);
    if (it == data_.end() || it->second.size() != size * count) return Fail("missing " + key);
    std::memcpy(v, it->second.data(), it->second.size());
  }
  template <typename T>
  void Vector(const char* name, std::vector<T>& v) {
    if (loading_) {
      auto it = data_.find(prefix_ + name);
      if (it == data_.end()) return Fail(std::string("missing ") + name);
      v.resize(it->second.size() / sizeof(T));
    }
    Bytes(name, v.data(), sizeof(T), v.size());
  }

  bool loading_ = false;
  std::string prefix_;
  std::map<std::string, std::vector<char>> data_;
};

void ExpectIdentical(const Recirculation& a, const Recirculation& b) {
  const double da[] = {a.time_s, a.time_se_s, a.window_s, a.complete_trips_time_s};
  const double db[] = {b.time_s, b.time_se_s, b.window_s, b.complete_trips_time_s};
  for (int k = 0; k < 4; ++k) EXPECT_EQ(std::memcmp(&da[k], &db[k], sizeof(double)), 0) << k;
  EXPECT_EQ(a.particles, b.particles);
  EXPECT_EQ(a.entries, b.entries);
  EXPECT_EQ(a.particles_entered, b.particles_entered);
  EXPECT_EQ(a.complete_trips_particles, b.complete_trips_particles);
  EXPECT_EQ(a.intervals, b.intervals);
}

// Saved after 0.2 s (before W starts) or after 3 s, restored into a fresh tracker and continued
// to 8 s: the same result as the tracker that never stopped.
TEST(RecirculationRenewalTest, CheckpointRoundTripIsBitForBit) {
  for (const int stop : {20, 300}) {
    SCOPED_TRACE("saved at step " + std::to_string(stop));
    SyntheticBed bed(500, 7);
    RecirculationTracker whole(kOmega, kR), first(kOmega, kR), resumed(kOmega, kR);
    MemoryArchive ar;
    for (int s = 0; s <= 800; ++s) {
      const double t = s * kDt;
      const Particles& p = bed.At(t);
      whole.Observe(p, t);
      if (s < stop) first.Observe(p, t);
      if (s == stop) {
        first.Visit(ar);
        ar.set_loading(true);
        resumed.Visit(ar);
        ASSERT_TRUE(ar.ok()) << ar.error();
        EXPECT_GE(ar.fields(), 10u);
      }
      if (s >= stop) resumed.Observe(p, t);
    }
    EXPECT_EQ(resumed.observations(), whole.observations());
    ExpectIdentical(resumed.Result(), whole.Result());
    EXPECT_FALSE(std::isnan(whole.Result().time_s));
  }
}

// A checkpoint of another bed size (or a damaged one) is refused, not half-restored silently.
TEST(RecirculationRenewalTest, CheckpointWithArraysOfDifferentLengthsFails) {
  SyntheticBed bed(10, 3);
  RecirculationTracker a(kOmega, kR);
  a.Observe(bed.At(0.0), 0.0);
  MemoryArchive ar;
  a.Visit(ar);
  std::vector<int32_t> shorter(5, 0);
  ar.Field("entries", shorter);  // overwrite the saved entries with 5 values
  ar.set_loading(true);
  RecirculationTracker b(kOmega, kR);
  b.Visit(ar);
  EXPECT_FALSE(ar.ok());
}

}  // namespace
}  // namespace dem
