#pragma once
// Characters that already have ARKit blendshapes (Faceit, Character Creator, VRoid perfect sync,
// Ready Player Me): their morph target names recognised and mapped onto the face kit's
// expressions, so they are driven directly, with no fit.
#include <string>
#include <vector>

namespace mien {

/// Returns a name's key: its words lower-cased and joined, L/R spelled left/right
/// ("A14_Eye_Blink_L", "eyeBlinkLeft", "EyeBlink.L" → "eyeblinkleft").
std::string blendshape_key(const std::string& name);

/// Returns the ARKit camelCase name a morph target name stands for ("blendShape1.jawOpen",
/// "A25_Jaw_Open", "JawOpen", "jaw_open" → "jawOpen"), or "" when it is none of the 52.
/// Leading words that are not part of a name (prefixes such as "blendShape1.", "A01_", "BS_")
/// are skipped.
std::string arkit_camel_name(const std::string& name);

/// How a file's morph targets drive the kit's expressions.
struct BlendshapeMatch {
  /// Per kit expression: the morph target driving it (-1: none) and the share of that target's
  /// displacement it takes (1, or ½ for the halves of one-sided ARKit shapes: browInnerUp and
  /// cheekPuff drive the kit's _L and _R, so posing both at w gives the target at w).
  std::vector<int> morph;
  std::vector<double> share;
  int covered = 0;                    ///< kit expressions driven.
  std::vector<std::string> ignored;   ///< morph names that are not ARKit shapes (or duplicates).
  /// True when the morphs are an ARKit rig: ≥ 40 of the kit's expressions, jawOpen and both blinks.
  bool is_arkit_rig() const { return ok; }
  bool ok = false;
};

/// Matches morph target names to the kit's expression names (kit order).
BlendshapeMatch match_blendshapes(const std::vector<std::string>& morph_names,
                                  const std::vector<std::string>& kit_names);

}  // namespace mien
