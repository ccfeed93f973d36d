#pragma once
// The window's pixels kept between frames: ImGui's frame is drawn into a persistent off-screen
// image only where it changed (RedrawTracker), then copied to the window. On a software renderer
// this makes an idle frame cost ~0 and a drag frame cost only the panels that move.
// Needs a current GL context.
#include <imgui.h>

#include <functional>
#include <vector>

#include "redraw.h"

namespace mien::studio {

class Compositor {
 public:
  /// Where the window image lives. BackBuffer: the window's own back buffer, shown by copying
  /// the redrawn rectangles to the front (GLX_MESA_copy_sub_buffer: no swap, so the back buffer
  /// keeps its pixels, and no full-window copy). Offscreen: a texture, blitted whole, then swapped.
  enum class Target { BackBuffer, Offscreen };
  /// copy_to_front: for BackBuffer, copies a rectangle (GL pixels, y up) to the front buffer.
  explicit Compositor(Target target = Target::Offscreen, std::function<void(int, int, int, int)> copy_to_front = {});
  ~Compositor();
  Compositor(const Compositor&) = delete;
  Compositor& operator=(const Compositor&) = delete;

  /// Redraws the frame into the window image where it changed or where `extra` says (e.g. the
  /// 3D view's texture was redrawn), clearing those pixels to `bg` first. Returns the
  /// rectangles redrawn; empty means the image is unchanged. `timed_owner`: a window name part
  /// ("/##portrait_") whose list is drawn and glFinish-timed apart (last_timed_ms).
  /// `opaque`: a texture whose every texel has alpha 1 (the 3D view's), drawn by one image
  /// command (ImDrawList::AddImage): where that image covers whole pixels, what is drawn under
  /// it (the clear, the window's background) is left out and the image is drawn without
  /// blending; the pixels are the same (what lies under an opaque texel does not show).
  std::vector<PixelRect> draw(ImDrawData* dd, std::vector<PixelRect> extra, const float bg[3],
                              const char* timed_owner = nullptr, ImTextureID opaque = nullptr);
  /// The pixels the last draw() left to the opaque image alone (framebuffer pixels, y down).
  const std::vector<PixelRect>& last_opaque() const { return opaque_rects_; }
  /// Shows the rectangles redrawn: Offscreen copies the whole image to the back buffer (the caller
  /// swaps next), BackBuffer copies those rectangles to the front. Returns whether to swap.
  bool present(const std::vector<PixelRect>& rects);
  /// Reads the window image: RGBA, bottom row first (glReadPixels order).
  std::vector<unsigned char> read_pixels() const;
  /// Forces a full redraw next frame.
  void invalidate() { tracker_.invalidate(); }
  int width() const { return width_; }
  int height() const { return height_; }
  double last_timed_ms() const { return timed_ms_; }

 private:
  void resize(int w, int h);
  Target target_;
  std::function<void(int, int, int, int)> copy_to_front_;
  RedrawTracker tracker_;
  unsigned fbo_ = 0, tex_ = 0;
  int width_ = 0, height_ = 0;
  double timed_ms_ = 0;
  std::vector<PixelRect> opaque_rects_;
};

}  // namespace mien::studio
