// A mouth corner is one handle (poser/handles.h): its partner follows a drag unless placed before.
#include <algorithm>

#include "default_data.h"
#include "mien/core/errors.h"
#include "mien/poser/handles.h"

using namespace mien;
using namespace mien::test;

namespace {
int point_named(const Layout& L, const std::string& n) {
  const auto i = L.index_of(n);
  if (!i) ADD_FAILURE() << "no point " << n;
  return i.value_or(-1);
}
}  // namespace

TEST(HandlesTest, EachMouthCornerPairsItsTwoPointsAndNothingElse) {
  const Layout& L = default_portrait();
  int paired = 0;
  for (int i = 0; i < L.size(); ++i) {
    const std::vector<int> h = handle_of(L, i);
    ASSERT_FALSE(h.empty());
    EXPECT_EQ(h[0], i);
    if (h.size() == 1) continue;
    ASSERT_EQ(h.size(), 2u) << L.points[i].name;
    EXPECT_EQ(handle_of(L, h[1]), (std::vector<int>{h[1], i})) << "symmetric: " << L.points[i].name;
    EXPECT_EQ(L.points[i].region, L.points[h[1]].region);
    ++paired;
  }
  EXPECT_EQ(paired, 4) << "two corners, two points each";
  EXPECT_EQ(handle_of(L, point_named(L, "lip_outer_corner_left")),
            (std::vector<int>{point_named(L, "lip_outer_corner_left"), point_named(L, "lip_inner_corner_left")}));
  EXPECT_THROW(handle_of(L, -1), InvalidInput);
  EXPECT_THROW(handle_of(L, L.size()), InvalidInput);
}

TEST(HandlesTest, APartnerMovesByTheDraggedPointsDisplacementUnlessPlacedOrDraggedItself) {
  const Layout& L = default_portrait();
  const int outer = point_named(L, "lip_outer_corner_left"), inner = point_named(L, "lip_inner_corner_left");
  const int brow = point_named(L, "brow_left_upper_2");
  Eigen::RowVectorXd from = Eigen::RowVectorXd::LinSpaced(2 * L.size(), -1, 1);
  Eigen::RowVectorXd to = from;
  to.segment<2>(2 * outer) += Eigen::RowVector2d(0.3, -0.4);
  to.segment<2>(2 * brow) += Eigen::RowVector2d(0, 0.2);

  const HandleDrag h = with_handles(L, from, to, {brow, outer, outer});
  std::vector<int> want = {brow, outer, inner};
  std::sort(want.begin(), want.end());
  EXPECT_EQ(h.moved, want) << "ascending, each once, the partner added";
  EXPECT_EQ(h.to.segment<2>(2 * inner), from.segment<2>(2 * inner) + Eigen::RowVector2d(0.3, -0.4));
  for (int i = 0; i < L.size(); ++i) {
    if (i == inner) continue;
    EXPECT_EQ(h.to.segment<2>(2 * i), to.segment<2>(2 * i)) << "point " << i;
  }

  // A partner placed by an earlier drag stays where it was put.
  const HandleDrag kept = with_handles(L, from, to, {outer}, {inner});
  EXPECT_EQ(kept.moved, std::vector<int>{outer});
  EXPECT_EQ(kept.to, to);
  // Both points dragged: each keeps its own place.
  Eigen::RowVectorXd both = to;
  both.segment<2>(2 * inner) += Eigen::RowVector2d(-0.1, 0.05);
  const HandleDrag two = with_handles(L, from, both, {outer, inner});
  EXPECT_EQ(two.to, both);
  EXPECT_EQ(two.moved.size(), 2u);

  EXPECT_THROW(with_handles(L, from.head(2 * L.size() - 2), to, {outer}), InvalidInput);
  EXPECT_THROW(with_handles(L, from, to, {L.size()}), InvalidInput);
}

TEST(HandlesTest, ThePartnersADragAddsAreTheUnmovedUnpinnedOnesEachOnce) {
  const Layout& L = default_portrait();
  const int outer_l = point_named(L, "lip_outer_corner_left"), inner_l = point_named(L, "lip_inner_corner_left");
  const int outer_r = point_named(L, "lip_outer_corner_right"), inner_r = point_named(L, "lip_inner_corner_right");
  const int brow = point_named(L, "brow_left_upper_2");

  EXPECT_TRUE(handle_partners(L, {brow}).empty()) << "a point with no partner adds none";
  EXPECT_EQ(handle_partners(L, {outer_l, brow, outer_l}), (std::vector<HandlePartner>{{inner_l, outer_l}}));
  EXPECT_TRUE(handle_partners(L, {outer_l, inner_l}).empty()) << "both dragged: each its own place";
  EXPECT_TRUE(handle_partners(L, {outer_l}, {inner_l}).empty()) << "a placed partner stays";
  std::vector<HandlePartner> want = {{inner_l, outer_l}, {outer_r, inner_r}};
  std::sort(want.begin(), want.end(), [](const HandlePartner& a, const HandlePartner& b) { return a.partner < b.partner; });
  EXPECT_EQ(handle_partners(L, {inner_r, outer_l}, {brow}), want) << "ascending by partner";
  EXPECT_THROW(handle_partners(L, {L.size()}), InvalidInput);
}
