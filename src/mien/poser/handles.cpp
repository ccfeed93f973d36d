#include "mien/poser/handles.h"

#include <algorithm>
#include <string>

#include "mien/core/errors.h"

namespace mien {

std::vector<int> handle_of(const Layout& L, int i) {
  if (i < 0 || i >= L.size())
    throw InvalidInput(L.name + ": point " + std::to_string(i) + " outside 0.." + std::to_string(L.size() - 1));
  std::vector<int> out{i};
  const std::string& n = L.points[i].name;
  for (const auto& [a, b] : {std::pair<std::string, std::string>{"lip_outer_corner_", "lip_inner_corner_"},
                             std::pair<std::string, std::string>{"lip_inner_corner_", "lip_outer_corner_"}})
    if (n.rfind(a, 0) == 0)
      if (const auto j = L.index_of(b + n.substr(a.size())); j && *j != i) out.push_back(*j);
  return out;
}

std::vector<HandlePartner> handle_partners(const Layout& L, const std::vector<int>& moved,
                                           const std::vector<int>& pinned) {
  std::vector<int> own = moved;
  std::sort(own.begin(), own.end());
  own.erase(std::unique(own.begin(), own.end()), own.end());
  std::vector<HandlePartner> out;
  for (int i : own)
    for (int j : handle_of(L, i)) {
      if (std::binary_search(own.begin(), own.end(), j)) continue;  // dragged itself: its own place
      if (std::find(pinned.begin(), pinned.end(), j) != pinned.end()) continue;  // placed before: stays
      out.push_back({j, i});
    }
  // A handle is a pair, so a partner follows one moved point: no repeats to drop.
  std::sort(out.begin(), out.end(), [](const HandlePartner& a, const HandlePartner& b) { return a.partner < b.partner; });
  return out;
}

HandleDrag with_handles(const Layout& L, const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to,
                        const std::vector<int>& moved, const std::vector<int>& pinned) {
  if (from.size() != 2 * L.size() || to.size() != 2 * L.size())
    throw InvalidInput(L.name + ": a drag of " + std::to_string(from.size() / 2) + " / " + std::to_string(to.size() / 2) +
                       " points, the layout has " + std::to_string(L.size()));
  HandleDrag h{moved, to};
  for (const auto& [j, i] : handle_partners(L, moved, pinned)) {
    h.to.segment<2>(2 * j) = from.segment<2>(2 * j) + (to.segment<2>(2 * i) - from.segment<2>(2 * i));
    h.moved.push_back(j);
  }
  std::sort(h.moved.begin(), h.moved.end());
  h.moved.erase(std::unique(h.moved.begin(), h.moved.end()), h.moved.end());
  return h;
}

}  // namespace mien
