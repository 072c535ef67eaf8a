#include "core/engine/world.h"

#include <algorithm>
#include <cmath>

#include <omp.h>

#include "core/engine/skin_policy.h"

namespace dem {

World::World(const WorldConfig& config)
    : config_(config),
      friction_(config.species.friction > 0.0 || config.species.wall_friction > 0.0),
      pair_params_(ParticleContactParams(config.species)),
      wall_params_(WallContactParams(config.species)),
      list_(config.skin, friction_),
      integrator_(config.dt, config.gravity) {
  config_.threads = std::max(1, config_.threads);
  pairs_.SetSimdLevel(config_.simd);
}

size_t World::AddParticle(const Vec3& x, const Vec3& v, double diameter, const Vec3& w) {
  ready_ = false;
  forces_valid_ = false;
  r_max_ = std::max(r_max_, 0.5 * diameter);
  return p_.Add(x, v, w, diameter, config_.species.density);
}

void World::SetSmoothWall(double radius) {
  ready_ = false;
  forces_valid_ = false;
  smooth_.emplace();
  smooth_->radius = radius;
}

void World::SetRoughWall(std::shared_ptr<const RoughWall> wall, double tumbler_radius) {
  ready_ = false;
  forces_valid_ = false;
  rough_.emplace(std::move(wall), tumbler_radius, skin_, friction_);
}

void World::AddPlaneWall(const Vec3& point, const Vec3& normal) {
  ready_ = false;
  forces_valid_ = false;
  PlaneWall plane;
  plane.point = point;
  plane.normal = normal.normalized();
  planes_.push_back(std::move(plane));
}

void World::Prepare() {
  const size_t n = p_.size();
  // An adapted skin is kept across a re-preparation (a changed wall angle, say).
  if (!config_.adaptive_skin || skin_ <= 0.0) skin_ = DefaultSkin();
  list_.set_skin(skin_);
  if (smooth_) smooth_->zeta.resize(n, Vec3::Zero());
  for (PlaneWall& plane : planes_) plane.zeta.resize(n, Vec3::Zero());
  if (rough_) rough_->set_skin(skin_);  // the default skin is only known once particles exist
  Rebuild();
  if (!forces_valid_) {
    if (friction_) {
      ComputeForces<true, false>();
    } else {
      ComputeForces<false, false>();
    }
  }
  ready_ = true;
  forces_valid_ = true;
}

void World::Rebuild(double max_d2) {
  if (config_.adaptive_skin && max_d2 >= 0.0 && steps_since_build_ > 0) {
    skin_ = SkinPolicy::Choose(std::sqrt(max_d2) / static_cast<double>(steps_since_build_),
                               2.0 * r_max_);
    list_.set_skin(skin_);
    if (rough_) rough_->set_skin(skin_);
  }
  steps_since_build_ = 0;
  // Sorting the arrays by cell keeps neighbours close in memory and keeps each thread's reactions
  // within a short index range (see PairForceCompute).
  std::vector<uint32_t> order;
  if (config_.reorder_every > 0 && list_.builds() % config_.reorder_every == 0 && p_.size() > 1) {
    CellGrid grid;
    grid.Bin(p_.x, 2.0 * r_max_ + skin_);
    order = grid.order;
    p_.Permute(order);
    if (smooth_) PermuteVector(smooth_->zeta, order);
    for (PlaneWall& plane : planes_) PermuteVector(plane.zeta, order);
  }
  list_.Build(p_, order, config_.threads);
  if (smooth_) smooth_->SelectCandidates(p_, skin_);
  if (rough_) rough_->Build(p_, theta_, order, config_.threads);
  // Wall contacts are evaluated by the thread that owns the particle's row: count them in the
  // split.
  if (smooth_ || rough_) {
    std::vector<uint32_t> extra(p_.size(), 0);
    if (smooth_) {
      for (uint32_t i : smooth_->candidates) extra[i] += 2;
    }
    if (rough_) {
      for (uint32_t i : rough_->particles()) extra[i] += 2 * rough_->candidates(i);
    }
    list_.AddRowWork(extra);
  }
}

void World::Run(int64_t steps) {
  for (int64_t s = 0; s < steps; ++s) {
    if (friction_) {
      StepImpl<true>(s + 1 < steps);
    } else {
      StepImpl<false>(s + 1 < steps);
    }
  }
}

template <bool kFriction>
void World::StepImpl(bool drift_next) {
  if (!ready_) Prepare();
  double d2;
  if (drifted_) {  // by the step before, inside Run
    d2 = drifted_d2_;
    drifted_ = false;
  } else {
    d2 = integrator_.KickDrift<kFriction>(p_, list_.reference_positions(), list_.work_, team());
  }
  theta_ += omega_ * config_.dt;
  time_ += config_.dt;
  ++steps_since_build_;
  if (list_.NeedsRebuild(d2) || (rough_ && rough_->NeedsRebuild(p_, theta_, &team()))) Rebuild(d2);
  ComputeForces<kFriction, true>(drift_next);
  ++steps_;
}

template <bool kFriction, bool kKick>
void World::ComputeForces(bool drift_next) {
  const double dt = config_.dt;
  LinearSpringDashpot<kFriction> eval{pair_params_, dt};
  const Vec3 omega(omega_, 0.0, 0.0);
  // Walls after the pair reduction, on each share's own rows: a wall contact touches only its
  // particle, so the shares write disjoint entries; then the closing half kick of those rows (and
  // with `drift_next` the next step's kick and drift).
  if (drift_next) share_d2_.assign(team().size(), 0.0);
  auto rows_done = [&](size_t i0, size_t i1, int share, double* max_ratio) {
    if (smooth_) {
      const std::vector<uint32_t>& c = smooth_->candidates;
      const size_t b = std::lower_bound(c.begin(), c.end(), i0) - c.begin();
      const size_t e = std::lower_bound(c.begin(), c.end(), i1) - c.begin();
      smooth_->AddForces<kFriction>(wall_params_, dt, omega, b, e, p_, max_ratio);
    }
    if (rough_) {
      const std::vector<uint32_t>& c = rough_->particles();
      const size_t b = std::lower_bound(c.begin(), c.end(), i0) - c.begin();
      const size_t e = std::lower_bound(c.begin(), c.end(), i1) - c.begin();
      rough_->AddForces<kFriction>(wall_params_, dt, omega_, theta_, b, e, p_, max_ratio);
    }
    for (PlaneWall& plane : planes_)
      plane.AddForces<kFriction>(wall_params_, dt, i0, i1, p_, max_ratio);
    if (kKick && drift_next) {
      // The closing kick, then the next step's first kick and drift: these rows are complete
      // (their forces final), and no other share reads their positions or velocities any more
      // (PairForceCompute::Compute).
      const double d2 =
          integrator_.KickDriftRange<kFriction, 2>(p_, list_.reference_positions(), i0, i1);
      share_d2_[share] = std::max(share_d2_[share], d2);
    } else if (kKick) {
      integrator_.KickRange<kFriction>(p_, i0, i1);
    }
  };
  const double ratio = pairs_.Compute(eval, list_, p_, team(), rows_done);
  max_overlap_ratio_ = std::max(max_overlap_ratio_, ratio);
  if (kKick && drift_next) {
    drifted_d2_ = *std::max_element(share_d2_.begin(), share_d2_.end());
    drifted_ = true;
  }
}

double World::KineticEnergy() const {
  double e = 0.0;
  for (size_t i = 0; i < p_.size(); ++i) {
    e += 0.5 * p_.mass[i] * p_.v[i].squaredNorm() + 0.5 * p_.w[i].squaredNorm() / p_.inv_inertia[i];
  }
  return e;
}

double World::GravitationalEnergy() const {
  double e = 0.0;
  for (size_t i = 0; i < p_.size(); ++i) e -= p_.mass[i] * config_.gravity.dot(p_.x[i]);
  return e;
}

double World::ElasticEnergy() const {
  // Spring energies 1/2 k_n delta^2 + 1/2 k_s |zeta|^2 of current contacts, from the lists as
  // built.
  const double ks = pair_params_.ks_over_kn;
  double e = 0.0;
  // Before the first step there is no list yet; a fresh scene's pairs are then counted as apart.
  for (size_t i = 0; i + 1 < list_.start_.size() && i < p_.size(); ++i) {
    for (uint32_t s = list_.start_[i]; s < list_.start_[i + 1]; ++s) {
      const uint32_t j = list_.j_[s];
      const double delta = p_.radius[i] + p_.radius[j] - (p_.x[i] - p_.x[j]).norm();
      if (delta <= 0.0) continue;
      const double kn =
          p_.mass[i] * p_.mass[j] / (p_.mass[i] + p_.mass[j]) * pair_params_.kn_per_meff;
      e += 0.5 * kn * delta * delta;
      if (friction_) e += 0.5 * ks * kn * list_.zeta_[s].squaredNorm();
    }
  }
  const double kw = wall_params_.kn_per_meff;
  if (smooth_) {
    for (size_t i = 0; i < p_.size(); ++i) {
      const double delta = p_.x[i].norm() + p_.radius[i] - smooth_->radius;
      if (delta <= 0.0) continue;
      e += 0.5 * p_.mass[i] * kw * delta * delta;
      if (friction_ && i < smooth_->zeta.size())
        e += 0.5 * ks * p_.mass[i] * kw * smooth_->zeta[i].squaredNorm();
    }
  }
  for (const PlaneWall& plane : planes_) {
    for (size_t i = 0; i < p_.size(); ++i) {
      const double delta = p_.radius[i] - (p_.x[i] - plane.point).dot(plane.normal);
      if (delta <= 0.0) continue;
      e += 0.5 * p_.mass[i] * kw * delta * delta;
      if (friction_ && i < plane.zeta.size())
        e += 0.5 * ks * p_.mass[i] * kw * plane.zeta[i].squaredNorm();
    }
  }
  return e;
}

std::vector<std::pair<uint32_t, uint32_t>> World::TouchingPairs() const {
  std::vector<std::pair<uint32_t, uint32_t>> out;
  for (size_t i = 0; i < p_.size() && i + 1 < list_.start_.size(); ++i) {
    for (uint32_t s = list_.start_[i]; s < list_.start_[i + 1]; ++s) {
      const uint32_t j = list_.j_[s];
      const double rs = p_.radius[i] + p_.radius[j];
      if ((p_.x[i] - p_.x[j]).squaredNorm() < rs * rs) out.emplace_back(i, j);
    }
  }
  return out;
}

}  // namespace dem
