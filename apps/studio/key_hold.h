#pragma once
// Dear ImGui 1.86 samples the held keys (io.KeysDown) once per frame, so a key pressed and
// released between two frames — a quick Ctrl+Z, typical when a frame takes 50 ms on a software
// renderer — is never seen down and the shortcut is ignored. KeyHold holds such a release back
// until one frame has seen the key down. Plain logic (no GLFW, no ImGui): the app feeds it the
// window system's key events and applies what it returns.
#include <algorithm>
#include <utility>
#include <vector>

namespace mien::studio {

class KeyHold {
 public:
  /// A key event from the window system. Returns true when it is to be passed on now; false
  /// for a release held back (the key went down since the last frame: release_due() gives it).
  bool event(int key, bool press, int mods) {
    if (press) {
      fresh_.push_back(key);
      held_.erase(std::remove_if(held_.begin(), held_.end(), [&](auto& h) { return h.first == key; }), held_.end());
      return true;
    }
    if (std::find(fresh_.begin(), fresh_.end(), key) != fresh_.end()) {
      held_.push_back({key, mods});
      return false;
    }
    return true;
  }
  /// Call after a frame has sampled the keys: returns the releases held back (key, mods), to
  /// pass on now, and starts the next frame.
  std::vector<std::pair<int, int>> release_due() {
    fresh_.clear();
    return std::exchange(held_, {});
  }

 private:
  std::vector<int> fresh_;                   ///< keys pressed since the last frame.
  std::vector<std::pair<int, int>> held_;    ///< releases held back.
};

}  // namespace mien::studio
