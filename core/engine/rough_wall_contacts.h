// Contacts between bed particles and the rough wall (core/engine/rough_wall.h). The wall particles
// are fixed in the tumbler frame, which is turned by an angle theta about the x axis relative to
// the lab frame: they are never integrated nor re-binned. At each list build every bed particle
// near the wall is turned into the tumbler frame (rotation by -theta) and the wall grid gives its
// candidate wall particles; between builds a wall centre is turned into the lab frame (rotation by
// theta) to evaluate the contact with the same kernel as everywhere (infinite mass, wall velocity
// Omega x r_w).
//
// The list stays valid while no candidate has moved more than skin in the tumbler frame (the wall
// turning under a resting particle counts): the wall particles do not move in that frame, so a
// contact missed at the build needs the whole skin, not half of it as between two moving
// particles. The lab-frame test of the pair list (skin/2) keeps the other particles away.
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/engine/archive.h"
#include "core/engine/particles.h"
#include "core/engine/rough_wall.h"
#include "core/engine/thread_team.h"
#include "core/engine/walls.h"

namespace dem {

// Lab <- tumbler: rotation by theta about x.
inline Vec3 RotateX(const Vec3& a, double c, double s) {
  return Vec3(a[0], c * a[1] - s * a[2], s * a[1] + c * a[2]);
}

class RoughWallContacts {
 public:
  RoughWallContacts(std::shared_ptr<const RoughWall> wall, double tumbler_radius, double skin,
                    bool keep_history)
      : wall_(std::move(wall)),
        tumbler_radius_(tumbler_radius),
        skin_(skin),
        keep_history_(keep_history) {}

  const RoughWall& wall() const { return *wall_; }
  std::shared_ptr<const RoughWall> shared_wall() const { return wall_; }
  double tumbler_radius() const { return tumbler_radius_; }
  double skin() const { return skin_; }
  void set_skin(double skin) { skin_ = skin; }
  size_t pair_count() const { return k_.size(); }

  // Rebuilds the candidate pairs at tumbler angle theta. `previous_index` as in
  // NeighborList::Build.
  void Build(const Particles& p, double theta, const std::vector<uint32_t>& previous_index,
             int threads);
  // True when a candidate moved more than skin in the tumbler frame since the build.
  bool NeedsRebuild(const Particles& p, double theta, ThreadTeam* team = nullptr) const;

  // Adds the forces of candidate particles [begin, end) of `particles()`; omega about x.
  template <bool kFriction>
  [[gnu::noinline]] void AddForces(const ContactParams& params, double dt, double omega,
                                   double theta, size_t begin, size_t end, Particles& p,
                                   double* max_overlap_ratio);

  // The candidate pairs, their histories and reference positions, for checkpoints (the wall
  // particles themselves are regenerated from the job's seed). `n`: the bed particle count.
  void Visit(Archive& ar, size_t n);

  // Particles with at least one candidate wall particle.
  const std::vector<uint32_t>& particles() const { return particles_; }
  // Candidate wall particles of bed particle i.
  uint32_t candidates(size_t i) const { return start_[i + 1] - start_[i]; }
  // (bed particle, wall particle) pairs that overlap at angle theta, from the candidates (tests
  // compare them with a search of the whole wall).
  std::vector<std::pair<uint32_t, uint32_t>> TouchingPairs(const Particles& p, double theta) const;

 private:
  std::shared_ptr<const RoughWall> wall_;
  double tumbler_radius_;
  double skin_;
  bool keep_history_;
  std::vector<uint32_t> particles_;
  std::vector<Vec3> x_ref_tumbler_;  // per entry of particles_
  std::vector<uint32_t> start_;      // CSR over all bed particles (N + 1)
  std::vector<uint32_t> k_;          // wall-particle indices, increasing within a row
  std::vector<Vec3> zeta_;
};

template <bool kFriction>
void RoughWallContacts::AddForces(const ContactParams& params, double dt, double omega,
                                  double theta, size_t begin, size_t end, Particles& p,
                                  double* max_overlap_ratio) {
  // A near-wall particle has a dozen candidate wall spheres, of which one to three touch.
  const double c = std::cos(theta), s = std::sin(theta);
  const double rw = 0.5 * wall_->diameter();
  const Vec3* centres = wall_->centres().data();
  double max_ratio = *max_overlap_ratio;
  for (size_t q = begin; q < end; ++q) {
    const uint32_t i = particles_[q];
    const double ri = p.radius[i];
    const double touch = ri + rw;
    const double* xi = p.x[i].data();
    for (uint32_t e = start_[i]; e < start_[i + 1]; ++e) {
      const Vec3& ct = centres[k_[e]];
      // Wall centre in the lab frame (RotateX).
      const double cw0 = ct[0], cw1 = c * ct[1] - s * ct[2], cw2 = s * ct[1] + c * ct[2];
      const double d0 = xi[0] - cw0, d1 = xi[1] - cw1, d2 = xi[2] - cw2;
      const double dd = d0 * d0 + d1 * d1 + d2 * d2;
      if (dd >= touch * touch) {
        // Separated: a fresh spring at the next contact. Test before writing: most candidates are
        // apart and already clear.
        if constexpr (kFriction) {
          if (!zeta_[e].isZero(0.0)) zeta_[e].setZero();
        }
        continue;
      }
      const double dist = std::sqrt(dd);
      const double inv = 1.0 / dist;
      const double n[3] = {d0 * inv, d1 * inv, d2 * inv};
      // The wall's velocity Omega x (c_w + r_w n) at the contact point, Omega = (omega, 0, 0).
      const double wall_velocity[3] = {0.0, -omega * (cw2 + rw * n[2]), omega * (cw1 + rw * n[1])};
      ApplyWallContact<kFriction>(params, dt, n, touch - dist, wall_velocity, touch, i, p,
                                  kFriction ? &zeta_[e] : nullptr, &max_ratio);
    }
  }
  *max_overlap_ratio = max_ratio;
}

}  // namespace dem
