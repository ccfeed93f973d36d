// RedrawTracker: what it says changed between two ImGui frames (a real context, no GL).
#include <gtest/gtest.h>
#include <imgui.h>

#include <algorithm>
#include <cstdint>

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

namespace {

// The command of `list` drawing texture `tex` (nullptr: none).
const ImDrawCmd* command_of(const ImDrawList& list, ImTextureID tex) {
  for (const ImDrawCmd& c : list.CmdBuffer)
    if (!c.UserCallback && c.GetTexID() == tex) return &c;
  return nullptr;
}

}  // namespace

// The whole pixels an image fills (the compositor skips what lies under them): brute force over
// pixel squares inside the quad and the backend's scissor, for a quad on whole and on fractional
// coordinates, clipped on fractional coordinates, at two scales.
TEST(StudioRedraw, ImagePixelsAreTheWholePixelsTheQuadFillsInsideItsClip) {
  Frames f;
  const ImTextureID tex = reinterpret_cast<ImTextureID>(static_cast<intptr_t>(7));
  struct Case {
    ImVec2 a, b;   // the image's corners
    ImVec4 clip;   // pushed around it
  };
  for (const Case& k : {Case{{100, 50}, {300, 200}, {0, 0, 800, 600}}, Case{{100.4f, 50.6f}, {300.5f, 199.2f}, {0, 0, 800, 600}},
                        Case{{100, 50}, {300, 200}, {150.5f, 20, 260.25f, 120}}})
    for (float scale : {1.0f, 2.0f}) {
      ImGui::NewFrame();
      ImGui::SetNextWindowPos(ImVec2(0, 0));
      ImGui::SetNextWindowSize(ImVec2(800, 600));
      ImGui::Begin("main", nullptr, ImGuiWindowFlags_NoDecoration);
      ImDrawList* dl = ImGui::GetWindowDrawList();
      dl->AddCircleFilled(ImVec2(50, 50), 10, IM_COL32(255, 0, 0, 255), 16);
      dl->PushClipRect(ImVec2(k.clip.x, k.clip.y), ImVec2(k.clip.z, k.clip.w), true);
      dl->AddImage(tex, k.a, k.b);
      dl->PopClipRect();
      ImGui::End();
      ImGui::Render();
      const ImDrawList& list = *ImGui::GetDrawData()->CmdLists[0];
      const ImDrawCmd* img = command_of(list, tex);
      ASSERT_NE(img, nullptr);
      const int fb_h = static_cast<int>(600 * scale);
      const PixelRect r = image_pixels(list, *img, ImVec2(0, 0), ImVec2(scale, scale), fb_h);
      // The backend's scissor (imgui_impl_opengl3.cpp: truncated, y up).
      const float cx0 = k.clip.x * scale, cy0 = k.clip.y * scale, cx1 = k.clip.z * scale, cy1 = k.clip.w * scale;
      const int sx = int(cx0), sw = int(cx1 - cx0), sy = int(fb_h - cy1), sh = int(cy1 - cy0);
      const float x0 = std::max(k.a.x * scale, float(sx)), y0 = std::max(k.a.y * scale, float(fb_h - sy - sh));
      const float x1 = std::min(k.b.x * scale, float(sx + sw)), y1 = std::min(k.b.y * scale, float(fb_h - sy));
      long filled = 0;
      for (int y = 0; y < 600 * scale; ++y)
        for (int x = 0; x < 800 * scale; ++x) {
          const bool whole = x >= x0 && x + 1 <= x1 && y >= y0 && y + 1 <= y1;
          filled += whole;
          const bool in = x >= r.x0 && x < r.x1 && y >= r.y0 && y < r.y1;
          if (whole != in) {
            ADD_FAILURE() << "pixel " << x << "," << y << " scale " << scale << ": whole " << whole << " in " << in;
            return;
          }
        }
      EXPECT_GT(filled, 0);
      // Anything else is not an image: the font texture's commands (text, the circle).
      for (const ImDrawCmd& c : list.CmdBuffer)
        if (!c.UserCallback && c.GetTexID() != tex) {
          EXPECT_TRUE(image_pixels(list, c, ImVec2(0, 0), ImVec2(1, 1), 600).empty());
        }
    }
  // Two triangles on the box's corners that share an edge, not a diagonal, leave a quarter bare.
  ImGui::NewFrame();
  ImGui::SetNextWindowPos(ImVec2(0, 0));
  ImGui::SetNextWindowSize(ImVec2(800, 600));
  ImGui::Begin("main", nullptr, ImGuiWindowFlags_NoDecoration);
  ImDrawList* dl = ImGui::GetWindowDrawList();
  dl->PushTextureID(tex);
  dl->PrimReserve(6, 4);
  const ImVec2 c[4] = {{100, 100}, {200, 100}, {200, 200}, {100, 200}};
  for (const ImVec2& p : c) dl->PrimWriteVtx(p, ImVec2(0, 0), IM_COL32_WHITE);
  const ImDrawIdx base = static_cast<ImDrawIdx>(dl->_VtxCurrentIdx - 4);
  for (int i : {0, 1, 2, 0, 1, 3}) dl->PrimWriteIdx(static_cast<ImDrawIdx>(base + i));
  dl->PopTextureID();
  ImGui::End();
  ImGui::Render();
  const ImDrawList& list = *ImGui::GetDrawData()->CmdLists[0];
  const ImDrawCmd* img = command_of(list, tex);
  ASSERT_NE(img, nullptr);
  EXPECT_TRUE(image_pixels(list, *img, ImVec2(0, 0), ImVec2(1, 1), 600).empty());
}

TEST(StudioRedraw, SubtractRectLeavesDisjointPiecesCoveringTheRest) {
  unsigned seed = 99;
  auto next = [&](int n) { return static_cast<int>((seed = seed * 1103515245u + 12345u) >> 8) % n; };
  for (int trial = 0; trial < 300; ++trial) {
    const int ax = next(20), ay = next(20), bx = next(30) - 5, by = next(30) - 5;
    const PixelRect a{ax, ay, ax + next(15), ay + next(15)}, b{bx, by, bx + next(20), by + next(20)};
    const std::vector<PixelRect> out = subtract_rect(a, b);
    EXPECT_LE(out.size(), 4u);
    for (int y = -10; y < 50; ++y)
      for (int x = -10; x < 50; ++x) {
        auto in = [&](const PixelRect& r) { return x >= r.x0 && x < r.x1 && y >= r.y0 && y < r.y1; };
        int hits = 0;
        for (const PixelRect& r : out) hits += in(r);
        ASSERT_EQ(hits, in(a) && !in(b) ? 1 : 0) << "trial " << trial << " pixel " << x << "," << y;
      }
  }
}
