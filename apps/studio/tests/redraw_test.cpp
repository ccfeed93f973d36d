// RedrawTracker: what it says changed between two ImGui frames (a real context, no GL).
#include <gtest/gtest.h>
#include <imgui.h>

#include "redraw.h"

using namespace mien::studio;

namespace {

bool inside(const PixelRect& outer, float x0, float y0, float x1, float y1) {
  return outer.x0 <= x0 && outer.y0 <= y0 && outer.x1 >= x1 && outer.y1 >= y1;
}

struct Frames {
  ImGuiContext* ctx;
  RedrawTracker tracker;
  Frames() {
    ctx = ImGui::CreateContext();
    ImGuiIO& io = ImGui::GetIO();
    io.DisplaySize = ImVec2(800, 600);
    io.DeltaTime = 1.0f / 60;
    io.IniFilename = nullptr;
    unsigned char* px;
    int w, h;
    io.Fonts->GetTexDataAsRGBA32(&px, &w, &h);
  }
  ~Frames() { ImGui::DestroyContext(ctx); }
  // A window with a line of text and a dot at (x, 400), a tooltip-like second window optional.
  std::vector<PixelRect> frame(const char* text, float x, bool popup = false) {
    ImGui::NewFrame();
    ImGui::SetNextWindowPos(ImVec2(0, 0));
    ImGui::SetNextWindowSize(ImVec2(800, 600));
    ImGui::Begin("main", nullptr, ImGuiWindowFlags_NoDecoration);
    ImGui::TextUnformatted(text);
    ImGui::GetWindowDrawList()->AddCircleFilled(ImVec2(x, 400), 10, IM_COL32(255, 0, 0, 255), 16);
    ImGui::End();
    if (popup) {
      ImGui::SetNextWindowPos(ImVec2(500, 100));
      ImGui::SetNextWindowSize(ImVec2(200, 80));
      ImGui::Begin("other", nullptr, ImGuiWindowFlags_NoDecoration);
      ImGui::TextUnformatted("a second window");
      ImGui::End();
    }
    ImGui::Render();
    return tracker.update(*ImGui::GetDrawData());
  }
};

}  // namespace

TEST(StudioRedraw, OnlyWhatChangedIsRedrawn) {
  Frames f;
  const std::vector<PixelRect> first = f.frame("hello", 400);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0], (PixelRect{0, 0, 800, 600})) << "the first frame is drawn whole";
  f.frame("hello", 400);  // windows settle in their first frames
  EXPECT_TRUE(f.frame("hello", 400).empty()) << "an identical frame redraws nothing";

  const std::vector<PixelRect> moved = f.frame("hello", 440);
  ASSERT_EQ(moved.size(), 1u);
  EXPECT_TRUE(inside(moved[0], 390, 390, 410, 410)) << "covers where the dot was";
  EXPECT_TRUE(inside(moved[0], 430, 390, 450, 410)) << "and where it is";
  EXPECT_LT(moved[0].area(), 800 * 600 / 100) << "and little else";
  const std::vector<PixelRect> back = f.frame("hello", 400);  // against the last frame, not the one before
  ASSERT_EQ(back.size(), 1u);
  EXPECT_TRUE(inside(back[0], 390, 390, 410, 410) && inside(back[0], 430, 390, 450, 410)) << "moved back";
  EXPECT_TRUE(f.frame("hello", 400).empty()) << "and then still";
  f.frame("hello", 440);

  const std::vector<PixelRect> text = f.frame("hello, world", 440);
  ASSERT_EQ(text.size(), 1u);
  EXPECT_LT(text[0].y1, 60) << "a text change redraws its line, not the dot";

  std::vector<PixelRect> opened = f.frame("hello, world", 440, true);
  if (opened.empty()) opened = f.frame("hello, world", 440, true);  // a new window may wait a frame
  ASSERT_EQ(opened.size(), 1u);
  EXPECT_EQ(opened[0], (PixelRect{0, 0, 800, 600})) << "a window appearing redraws all";
  f.tracker.invalidate();
  EXPECT_EQ(f.frame("hello, world", 440, true).size(), 1u) << "invalidate: all again";
}

TEST(StudioRedraw, MergeRectsJoinsOverlapsAndCapsTheCount) {
  const auto two = merge_rects({{0, 0, 10, 10}, {5, 5, 20, 20}, {100, 100, 110, 110}, {0, 0, 0, 5}});
  ASSERT_EQ(two.size(), 2u) << "overlapping joined, empty dropped, disjoint kept";
  EXPECT_EQ(two[0], (PixelRect{0, 0, 20, 20}));
  EXPECT_EQ(two[1], (PixelRect{100, 100, 110, 110}));
  std::vector<PixelRect> many;
  for (int i = 0; i < 6; ++i) many.push_back({100 * i, 0, 100 * i + 10, 10});
  const auto one = merge_rects(many, 4);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0], (PixelRect{0, 0, 510, 10}));
}
