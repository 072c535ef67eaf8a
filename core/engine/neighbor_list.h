// Verlet list built from a cell list: the half list (j > i) of every pair whose surfaces are closer
// than `skin`, in CSR form, with each pair's tangential contact history stored next to it (as
// LAMMPS does with fix NEIGH_HISTORY). The list stays valid until some particle has moved more than
// skin / 2 since the build; histories of pairs in contact are carried over each rebuild, also
// across the locality reordering of the particle arrays.
#pragma once

#include <cstdint>
#include <vector>

#include "core/engine/archive.h"
#include "core/engine/particles.h"

namespace dem {

// Uniform grid over the particles' bounding box; after Bin(), cell c holds the particles
// order[cell_start[c]] .. order[cell_start[c+1]-1], in increasing index. Particles at a non-finite
// position or more than a kilometre out (strays) are in no cell: they come last in `order`, in the
// bin past the last cell.
class CellGrid {
 public:
  // The grid's cap is 8 cells per particle, never below this (8 MiB of cell_start); see CapCells.
  static constexpr double kMinCellCap = 1 << 21;

  void Bin(const std::vector<Vec3>& x, double cell_edge);
  size_t strays() const { return strays_; }
  bool IsStray(size_t i) const { return cell_of[i] == stray_bin_; }

  int nx() const { return n_[0]; }
  int ny() const { return n_[1]; }
  int nz() const { return n_[2]; }
  int CellCoord(double value, int axis) const;
  // Cells are numbered with the axis of largest extent varying slowest and that of smallest extent
  // fastest. Particles sorted by cell then find their neighbours (the 3 x 3 x 3 cells around
  // theirs) within two of the thinnest slabs of the grid: for a tumbler bed, slabs across the
  // rotation axis rather than horizontal ones through the whole wide bottom, 2-3 times fewer
  // particles (about 12% faster at 492,688 particles; thinner slabs still, by tiling the cells,
  // gained nothing more: bench/RESULTS.md).
  size_t CellIndex(int ix, int iy, int iz) const {
    return static_cast<size_t>(ix) * stride_[0] + static_cast<size_t>(iy) * stride_[1] +
           static_cast<size_t>(iz) * stride_[2];
  }

  std::vector<uint32_t> cell_start;  // cells + 2 (the strays' bin last)
  std::vector<uint32_t> order;       // particle indices sorted by cell (see CellIndex), stable
  std::vector<uint32_t> cell_of;     // cell of each particle

 private:
  void CapCells(const std::vector<Vec3>& x, double max_cells);

  double lo_[3] = {0, 0, 0};
  double inv_edge_ = 1.0;
  int n_[3] = {1, 1, 1};
  size_t stride_[3] = {1, 1, 1};
  size_t strays_ = 0;
  uint32_t stray_bin_ = 1;  // the index past the last cell
};

class NeighborList {
 public:
  // `skin`: extra distance beyond contact; `keep_history`: store tangential displacements (mu > 0).
  NeighborList(double skin, bool keep_history) : skin_(skin), keep_history_(keep_history) {}

  double skin() const { return skin_; }
  void set_skin(double skin) { skin_ = skin; }
  bool keep_history() const { return keep_history_; }

  // Rebuilds the list for the current positions. `previous_index[k]` is the index particle k had
  // when the list was last built (empty: unchanged indices); contact histories of touching pairs
  // are copied from the old list. `threads` >= 1.
  void Build(const Particles& p, const std::vector<uint32_t>& previous_index, int threads);

  // Positions at the last build; the integrator's drift returns the largest squared displacement
  // from them, and NeedsRebuild turns it into the rebuild decision (some particle moved > skin/2).
  const std::vector<Vec3>& reference_positions() const { return x_ref_; }
  bool NeedsRebuild(double max_displacement2) const {
    return max_displacement2 > 0.25 * skin_ * skin_;
  }

  size_t pair_count() const { return j_.size(); }
  int64_t builds() const { return builds_; }
  const CellGrid& grid() const { return grid_; }

  // Row i: neighbours j_[start_[i]] .. j_[start_[i+1]-1] (j > i, increasing); history in zeta_.
  std::vector<uint32_t> start_;
  std::vector<uint32_t> j_;
  std::vector<Vec3> zeta_;
  // With history: 1 where the pair touched at the last force evaluation. The force loop clears a
  // pair's history when its flag goes from 1 to 0 (separation), so it never has to read the 24-byte
  // history of the many listed pairs that are apart.
  std::vector<uint8_t> touching_;
  // reach_[i] (n + 1): one past the largest column of rows 0 .. i-1. A thread whose rows start at i
  // receives reactions from the threads below it on [i, reach_[i]) only; its rows from reach_[i]
  // on are complete as soon as its own pass is.
  std::vector<uint32_t> reach_;
  // Prefix sums (n + 1) of the estimated force-loop cost of each row at the build: kRowWeight per
  // row (its setup and closing kick), one per listed pair (the distance test), kTouchingWeight more
  // per touching pair (the contact law). The force loop splits rows between threads by it.
  std::vector<uint64_t> work_;
  static constexpr uint64_t kRowWeight = 2;
  static constexpr uint64_t kTouchingWeight = 8;
  // Adds `extra[i]` units to row i's cost (wall contacts, which the same thread evaluates after its
  // pair rows) and recomputes work_.
  void AddRowWork(const std::vector<uint32_t>& extra);

  // The list as built, with its histories and reference positions, for checkpoints: a restored
  // list continues exactly where the saved one was (same pairs, same split, same next rebuild).
  // `n`: the particle count, to check the sizes against.
  void Visit(Archive& ar, size_t n);

 private:
  // The list of the last build, whose springs the new one inherits.
  struct OldList {
    std::vector<uint32_t> start, j;
    std::vector<Vec3> zeta;
  };
  // Candidates j > i within r_i + r_j + skin of each row i, sorted, one block of rows per thread;
  // count[i] is row i's length.
  void FindRows(const Particles& p, int threads, std::vector<uint32_t>& count,
                std::vector<std::vector<uint32_t>>& cols) const;
  // start_, j_ and reach_ from the rows, concatenated in thread order.
  void PackRows(const std::vector<uint32_t>& count, const std::vector<std::vector<uint32_t>>& cols);
  // Pairs touching now: their count per row (for the thread split), and with history their flag
  // and, if they were listed before, their spring. Returns the counts.
  std::vector<uint32_t> MarkTouching(const Particles& p,
                                     const std::vector<uint32_t>& previous_index,
                                     const OldList& old, int threads);

  double skin_;
  bool keep_history_;
  int64_t builds_ = 0;
  CellGrid grid_;
  std::vector<Vec3> x_ref_;
};

// Looks up the history of (i, j), i < j, in a CSR list with sorted rows; null if absent.
const Vec3* FindHistory(const std::vector<uint32_t>& start, const std::vector<uint32_t>& cols,
                        const std::vector<Vec3>& hist, uint32_t i, uint32_t j);

}  // namespace dem
