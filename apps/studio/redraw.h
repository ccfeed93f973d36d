#pragma once
// What changed on screen between two ImGui frames, so that a software renderer (llvmpipe pays
// for every pixel it fills) redraws only that part of the window. No GL here: testable headless.
#include <imgui.h>

#include <string>
#include <vector>

namespace mien::studio {

/// A rectangle of framebuffer pixels, y down, half-open: [x0, x1) × [y0, y1).
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  long area() const { return empty() ? 0 : long(x1 - x0) * (y1 - y0); }
  bool operator==(const PixelRect&) const = default;
};

/// Merges overlapping or touching rectangles (and, past `max_rects`, everything into one box).
std::vector<PixelRect> merge_rects(std::vector<PixelRect> rects, size_t max_rects = 4);

/// Remembers the last frame's draw lists and returns where the next frame's pixels can differ.
class RedrawTracker {
 public:
  /// Returns the rectangles (framebuffer pixels of dd) where this frame's triangles differ from
  /// the last frame's: each triangle is compared with the one at the same place in its window's
  /// list (vertices, texture, clip rectangle), or, when the count changed, the equal beginning
  /// and end are matched; the differing ones in either frame count, clipped.
  /// The whole display on the first frame, after invalidate() or when the display size changes.
  std::vector<PixelRect> update(const ImDrawData& dd);
  /// Forgets the last frame: the next update returns the whole display.
  void invalidate() { lists_.clear(), valid_ = false; }

 private:
  struct Cmd {
    ImVec4 clip;
    ImTextureID texture;
    unsigned vtx_offset, idx_offset, count;
  };
  struct List {
    std::string owner;
    std::vector<ImDrawVert> vtx;
    std::vector<ImDrawIdx> idx;
    std::vector<Cmd> cmds;
  };
  std::vector<List> lists_, spare_;  ///< last frame's; the frame before's, reused (no allocation a frame)
  bool valid_ = false;
  int width_ = 0, height_ = 0;
};

/// The whole pixels [x0, x1) × [y0, y1) (framebuffer pixels, y down) that the image command `c` of
/// `list` fills: its two triangles, when they tile an axis-aligned box (ImDrawList::AddImage's quad),
/// inside its clip rectangle, scaled by `scale` from display position `origin`; an empty
/// rectangle for any other command. The clip counts as the scissor Dear ImGui's OpenGL3 backend
/// makes of it in a framebuffer `fb_height` pixels high.
PixelRect image_pixels(const ImDrawList& list, const ImDrawCmd& c, ImVec2 origin, ImVec2 scale, int fb_height);
/// a minus b: up to four disjoint rectangles (above, below, left, right of b).
std::vector<PixelRect> subtract_rect(const PixelRect& a, const PixelRect& b);

}  // namespace mien::studio
