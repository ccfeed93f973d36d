#pragma once
// The default data loaded once per test binary (the face kit takes a second or two).
#include "helpers.h"
#include "mien/database/database.h"
#include "mien/facekit/facekit.h"
#include "mien/io/layout.h"
#include "mien/io/livelink.h"
#include "mien/mocap/frames.h"

namespace mien::test {

inline const FaceKit& default_kit() {
  static const FaceKit kit = FaceKit::load(data_dir() + "/ICT-FaceKit/FaceXModel");
  return kit;
}
inline const Layout& default_markers() {
  static const Layout l = read_layout(default_layout_dir() + "/markers.csv");
  return l;
}
inline const Layout& default_portrait() {
  static const Layout l = read_layout(default_layout_dir() + "/portrait.csv");
  return l;
}
inline std::string take_path(const std::string& name) {
  return data_dir() + "/LiveLinkFace-takes/" + name + ".csv.gz";
}
/// Motion frames of the four default takes, in name order (S07-001, alex_rom_3, alex_rom_4, apfel).
inline const MotionFrames& default_frames() {
  static const MotionFrames f = [] {
    MotionFrames all;
    for (const char* t : {"S07-001", "alex_rom_3", "alex_rom_4", "apfel"})
      all.append(frames_from_take(default_kit(), default_markers(), default_portrait(), read_livelink(take_path(t))));
    return all;
  }();
  return f;
}
/// The database of the first three takes: apfel (take 3) held out, for tests on unseen frames.
inline const Database& db_without_apfel() {
  static const Database db =
      build_database(default_kit(), default_markers(), default_portrait(), default_frames().select_take(3, false));
  return db;
}

}  // namespace mien::test
