#include "core/analysis/band_tracker.h"

#include <algorithm>
#include <cmath>

#include "core/analysis/mean_fields.h"
#include "core/scene/sim_config.h"

namespace dem {

BandChoice ChooseBandSnapshot(const std::vector<double>& times, double tag_time_s,
                              double last_time_s, double circulation_time_s, int circulations) {
  BandChoice c;
  if (times.empty()) return c;
  c.index = times.size() - 1;
  const double t = circulation_time_s;
  if (!(t > 0.0) || !std::isfinite(t)) return c;
  // A relative tolerance so that a window of exactly n T counts n.
  const double fit = std::floor((last_time_s - tag_time_s) / t * (1.0 + 1e-12));
  // Compared in double before the cast: a window shorter than T (or a damaged time) counts 0.
  const int n = fit >= 1.0 ? static_cast<int>(std::min<double>(circulations, fit)) : 0;
  if (n < 1) {
    c.circulations = (times.back() - tag_time_s) / t;
    return c;
  }
  const double target = tag_time_s + n * t;
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < times.size(); ++i) {
    const double e = std::abs(times[i] - target);
    if (e < best) {
      best = e;
      c.index = i;
    }
  }
  c.circulations = n;
  return c;
}

double BandTracker::SnapshotInterval(int cells_per_axis, const BandOptions& options) {
  const double cells = static_cast<double>(cells_per_axis) * cells_per_axis;
  double interval = options.interval_s;
  if (std::isfinite(options.horizon_s) && options.max_values > 0)
    interval =
        std::max(interval, options.horizon_s * cells / static_cast<double>(options.max_values));
  return interval;
}

BandTracker::BandTracker(double tumbler_radius, double cell_edge, const BandOptions& options)
    : options_(options), h_(cell_edge) {
  half_ = GridHalfCells(tumbler_radius, cell_edge);
  n_ = 2 * half_ + 1;
  interval_s_ = SnapshotInterval(n_, options);
  volume_.assign(static_cast<size_t>(n_) * n_, 0.0);
}

void BandTracker::Tag(const Particles& p, double t_s) {
  int64_t max_id = -1;
  for (int64_t id : p.id) max_id = std::max(max_id, id);
  tag_.assign(static_cast<size_t>(max_id + 1), 0);
  for (size_t k = 0; k < p.size(); ++k) {
    const double x = p.x[k].x();
    if (x < options_.x_min || x > options_.x_max) continue;
    tag_[static_cast<size_t>(p.id[k])] = 1;
    ++tagged_count_;
  }
  tagged_ = true;
  tag_time_s_ = t_s;
}

void BandTracker::Observe(const Particles& p, double t_s) {
  if (!tagged_) Tag(p, t_s);
  const double since = t_s - tag_time_s_;
  if (since > options_.horizon_s) return;
  // Tested in double, like the positions below: a restored time far off (the horizon may be
  // infinite) skips the sample rather than reach the cast.
  const double slot = std::floor(since / interval_s_);
  if (!(slot >= 0.0 && slot < 0x1p53)) return;
  const int64_t index = static_cast<int64_t>(slot);
  if (current_samples_ > 0 && index != current_index_) CloseInterval();
  current_index_ = index;
  const double inv_h = 1.0 / h_;
  const double w = options_.slab_half_width;
  for (size_t k = 0; k < p.size(); ++k) {
    const size_t id = static_cast<size_t>(p.id[k]);
    if (id >= tag_.size() || !tag_[id]) continue;
    const Vec3& x = p.x[k];
    if (std::abs(x.y()) > w) continue;
    // Tested in double: a non-finite or far position never reaches the cast.
    const double tx = std::floor(x.x() * inv_h + 0.5) + half_;
    const double tz = std::floor(x.z() * inv_h + 0.5) + half_;
    if (!(tx >= 0.0 && tx < n_ && tz >= 0.0 && tz < n_)) continue;
    const int ix = static_cast<int>(tx), iz = static_cast<int>(tz);
    const double r = p.radius[k];
    volume_[static_cast<size_t>(iz) * n_ + ix] += 4.0 / 3.0 * kPi * r * r * r;
  }
  ++current_samples_;
  current_time_sum_ += t_s;
  last_time_s_ = t_s;
}

BandTracker::Snapshot BandTracker::Current() const {
  Snapshot s;
  s.time_s = current_time_sum_ / static_cast<double>(current_samples_);
  const double norm =
      1.0 / (static_cast<double>(current_samples_) * h_ * 2.0 * options_.slab_half_width * h_);
  s.compacity.resize(volume_.size());
  for (size_t c = 0; c < volume_.size(); ++c)
    s.compacity[c] = static_cast<float>(volume_[c] * norm);
  return s;
}

void BandTracker::CloseInterval() {
  snapshots_.push_back(Current());
  std::fill(volume_.begin(), volume_.end(), 0.0);
  current_samples_ = 0;
  current_time_sum_ = 0.0;
}

std::vector<double> BandTracker::SnapshotTimes() const {
  std::vector<double> times;
  times.reserve(snapshots_.size() + 1);
  for (const Snapshot& s : snapshots_) times.push_back(s.time_s);
  if (current_samples_ > 0)
    times.push_back(current_time_sum_ / static_cast<double>(current_samples_));
  return times;
}

BandDeformation BandTracker::Result(double circulation_time_s) const {
  BandDeformation b;
  b.x_min_m = options_.x_min;
  b.x_max_m = options_.x_max;
  b.slab_half_width_m = options_.slab_half_width;
  b.tagged_particles = tagged_count_;
  b.tag_time_s = tag_time_s_;
  b.nx = b.nz = n_;
  b.origin[0] = b.origin[1] = -half_ * h_;
  b.spacing = h_;
  b.interval_s = interval_s_;
  b.circulations_requested = options_.circulations;
  b.circulation_time_s = circulation_time_s;
  const std::vector<double> times = SnapshotTimes();
  b.snapshots = static_cast<int64_t>(times.size());
  if (times.empty()) return b;
  // The unfinished interval is built only if it is one of the two returned.
  auto snapshot = [&](size_t i) { return i < snapshots_.size() ? snapshots_[i] : Current(); };
  const Snapshot first = snapshot(0);
  b.initial_time_s = first.time_s;
  b.initial_compacity = first.compacity;
  const BandChoice choice = ChooseBandSnapshot(times, tag_time_s_, last_time_s_, circulation_time_s,
                                               options_.circulations);
  const Snapshot chosen = snapshot(choice.index);
  b.time_s = chosen.time_s;
  b.compacity = chosen.compacity;
  b.circulations = choice.circulations;
  return b;
}

void BandTracker::Visit(Archive& ar) {
  ar.Field("tagged", tagged_);
  ar.Field("tag_time_s", tag_time_s_);
  ar.Field("last_time_s", last_time_s_);
  ar.Field("tagged_count", tagged_count_);
  ar.Field("tag", tag_);
  ar.Field("current_index", current_index_);
  ar.Field("current_samples", current_samples_);
  ar.Field("current_time_sum", current_time_sum_);
  ar.Field("volume", volume_);
  ar.CheckCount("band: tagged_count", tagged_count_);
  // Observe floors (t - tag_time) / interval into the interval index; a tagged band has observed.
  if (tagged_) {
    ar.CheckFinite("band: tag_time_s", tag_time_s_);
    ar.CheckFinite("band: last_time_s", last_time_s_);
  }
  ar.CheckFinite("band: current_time_sum", current_time_sum_);
  ar.CheckCount("band: current_samples", current_samples_);
  if (ar.loading() && current_index_ < -1) ar.Fail("band: current_index below -1");
  // The snapshots as one time array and one flat array of nz*nx values each.
  const size_t cells = static_cast<size_t>(n_) * n_;
  std::vector<double> times;
  std::vector<float> values;
  if (!ar.loading()) {
    for (const Snapshot& s : snapshots_) {
      times.push_back(s.time_s);
      values.insert(values.end(), s.compacity.begin(), s.compacity.end());
    }
  }
  ar.Field("snapshot_time_s", times);
  ar.Field("snapshot_compacity", values);
  if (!ar.loading()) return;
  if (values.size() != times.size() * cells || volume_.size() != cells) {
    ar.Fail("band: snapshot sizes differ from the job's grid");
    return;
  }
  for (double t : times) ar.CheckFinite("band: snapshot_time_s", t);
  snapshots_.clear();
  for (size_t k = 0; k < times.size(); ++k) {
    snapshots_.push_back({times[k], std::vector<float>(values.begin() + k * cells,
                                                       values.begin() + (k + 1) * cells)});
  }
}

}  // namespace dem
