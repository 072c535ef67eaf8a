// World::Visit, the checkpoint of a World (core/engine/archive.h), in a file of its own: with
// -ffp-contract=fast (GCC's default) the compiler's choice of fused multiply-adds in world.cc can
// follow from whatever else that file holds, so code added there changed the step's bits (the
// state hash of dem_step_bench, measured). The step's file stays as it was.
#include <cassert>
#include <cstdint>
#include <string>
#include <vector>

#include "core/engine/skin_policy.h"
#include "core/engine/world.h"

namespace dem {

namespace {

// The restored particles are the scene's, each where its id says: ids a permutation of 0..n-1 and
// the per-particle constants those of that id in the freshly built scene (whose index is its id).
// Later code indexes by id and trusts the radii; a damaged file must stop here.
void CheckParticles(Archive& ar, const Particles& scene, const Particles& p) {
  const size_t n = p.size();
  std::vector<uint8_t> seen(n, 0);
  for (size_t k = 0; k < n; ++k) {
    const int64_t id = p.id[k];
    if (id < 0 || static_cast<uint64_t>(id) >= n || seen[id]) {
      ar.Fail("particles: ids are not a permutation of 0.." + std::to_string(n - 1));
      return;
    }
    seen[id] = 1;
    if (p.radius[k] != scene.radius[id] || p.mass[k] != scene.mass[id] ||
        p.inv_mass[k] != scene.inv_mass[id] || p.inv_inertia[k] != scene.inv_inertia[id]) {
      ar.Fail("particles: particle " + std::to_string(id) + " differs from this job's scene");
      return;
    }
  }
}

}  // namespace

void World::Visit(Archive& ar) {
  assert(!drifted_);  // a step boundary, never inside Run
  const size_t n_before = p_.size();
  // What the scene fixes, to check the restored values against.
  Particles scene;
  if (ar.loading()) {
    scene.radius = p_.radius;
    scene.mass = p_.mass;
    scene.inv_mass = p_.inv_mass;
    scene.inv_inertia = p_.inv_inertia;
  }
  const double r_max = r_max_;
  const double skin = DefaultSkin();
  const double d_max = 2.0 * r_max_;
  ar.Field("time", time_);
  ar.Field("steps", steps_);
  ar.Field("tumbler_angle", theta_);
  ar.Field("tumbler_angular_velocity", omega_);
  ar.Field("skin", skin_);
  ar.Field("steps_since_build", steps_since_build_);
  ar.Field("max_radius", r_max_);
  ar.Field("max_overlap_ratio", max_overlap_ratio_);
  ar.CheckCount("world: steps", steps_);
  ar.CheckCount("world: steps_since_build", steps_since_build_);
  ar.CheckFinite("world: time", time_);
  ar.CheckFinite("world: tumbler_angle", theta_);
  ar.CheckFinite("world: tumbler_angular_velocity", omega_);
  ar.CheckFinite("world: max_overlap_ratio", max_overlap_ratio_);
  if (ar.loading() && time_ < 0.0) ar.Fail("world: time below 0");
  // The skin sets the lists' reach (the rough wall's grid is built for the widest): the scene's,
  // or with an adaptive skin one that SkinPolicy can choose.
  const bool skin_ok = config_.adaptive_skin
                           ? skin_ >= SkinPolicy::kMinFraction * d_max * (1.0 - 1e-9) &&
                                 skin_ <= SkinPolicy::kMaxFraction * d_max * (1.0 + 1e-9)
                           : skin_ == skin;
  if (ar.loading() && (!skin_ok || r_max_ != r_max || steps_since_build_ < 0))
    ar.Fail("world: skin or largest radius differs from this job's scene");
  {
    ArchiveGroup g(ar, "particles");
    p_.Visit(ar);
  }
  const size_t n = p_.size();
  if (ar.loading() && n != n_before)
    ar.Fail("world: " + std::to_string(n) + " particles saved, the scene has " +
            std::to_string(n_before));
  if (ar.loading() && ar.ok()) CheckParticles(ar, scene, p_);
  {
    ArchiveGroup g(ar, "neighbor_list");
    list_.Visit(ar, n);
  }
  if (ar.loading() && list_.skin() != skin_)
    ar.Fail("neighbor_list: skin differs from the world's");
  if (smooth_) {
    ArchiveGroup g(ar, "smooth_wall");
    smooth_->Visit(ar, n);
  }
  if (rough_) {
    ArchiveGroup g(ar, "rough_wall_contacts");
    rough_->Visit(ar, n);
    if (ar.loading() && rough_->skin() != skin_)
      ar.Fail("rough_wall_contacts: skin differs from the world's");
  }
  for (size_t k = 0; k < planes_.size(); ++k) {
    ArchiveGroup g(ar, ("plane_" + std::to_string(k)).c_str());
    planes_[k].Visit(ar);
    if (ar.loading() && planes_[k].zeta.size() != n) ar.Fail("plane: zeta size");
  }
  if (!ar.loading()) return;
  // The saved state was taken between steps of a prepared World: lists and forces are current.
  ready_ = true;
  forces_valid_ = true;
}

}  // namespace dem
