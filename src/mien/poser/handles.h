#pragma once
// Handles: the portrait points a user means as one. A mouth corner is two points, where the outer
// and the inner lip line meet; a user who drags "the corner" means both, and one of them dragged
// alone left the other to propagation, which moved it a quarter as far (a smirk read as a weak
// smile; docs/ACCURACY.md, probes' fifteenth round). Every drag (the studio, `mien propagate`, the
// study's user, the probes) goes through with_handles, so a corner moves as one everywhere.
#include <Eigen/Core>
#include <vector>

#include "mien/io/layout.h"

namespace mien {

/// Returns the points that move as one handle with point i, i first: a mouth corner's outer and
/// inner point (the layout's `lip_outer_corner_S` and `lip_inner_corner_S`, S its side), {i}
/// for any other point or when the layout has no such partner. Throws InvalidInput when i is out
/// of range.
std::vector<int> handle_of(const Layout& L, int i);

/// A handle partner a drag adds: `partner` follows `by`, the moved point it is a handle with.
struct HandlePartner {
  int partner;
  int by;
  bool operator==(const HandlePartner&) const = default;
};

/// Returns the partners the drag of `moved` adds, ascending by partner, each once: every handle
/// partner of a moved point that is not itself moved and not in `pinned` (placed by an earlier drag:
/// it stays, as every placed point does). The rule of every drag: with_handles moves them, the studio
/// lists them as this drag's points. Throws InvalidInput on an index out of range.
std::vector<HandlePartner> handle_partners(const Layout& L, const std::vector<int>& moved,
                                           const std::vector<int>& pinned = {});

/// A drag with its handles completed.
struct HandleDrag {
  std::vector<int> moved;  ///< the moved points and their handle partners, ascending.
  Eigen::RowVectorXd to;   ///< `to` with each added partner moved by its moved point's displacement.
};

/// Returns the drag of `moved` from `from` to `to` (1×2P each) with every moved point's handle
/// partners moved by the same displacement. A partner that is itself moved keeps its own place, and
/// one in `pinned` (placed by an earlier drag) stays where it is, as every placed point does: the
/// first drag of a corner moves and places both points, a later one adjusts the point dragged (a
/// simulated user who could not place the two apart reached 78% of its targets from the library
/// instead of 100%; docs/ACCURACY.md, probes' fifteenth round). Throws InvalidInput on bad sizes or
/// indices.
HandleDrag with_handles(const Layout& L, const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to,
                        const std::vector<int>& moved, const std::vector<int>& pinned = {});

}  // namespace mien
