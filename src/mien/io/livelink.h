#pragma once
// Live Link Face CSV (Epic's iPhone ARKit capture): per-frame ARKit-52 blendshape coefficients.
#include <Eigen/Core>
#include <string>
#include <vector>

namespace mien {

/// The 52 ARKit blendshape names in Live Link Face column order.
const std::vector<std::string>& arkit_names();

/// One take: the valid frames of a Live Link Face CSV.
struct Take {
  std::string name;                    ///< file stem, e.g. "alex_rom_3".
  Eigen::MatrixXd weights;             ///< #frames×52, columns in arkit_names() order, in [0,1].
  std::vector<std::string> timecodes;  ///< one per valid frame.
  int dropouts = 0;                    ///< rows skipped because BlendShapeCount was 0.
  int clamped = 0;                     ///< values moved into [0,1].
  int missing_columns = 0;             ///< ARKit columns absent from the header (read as 0).
  std::vector<std::string> missing;    ///< their names.
  std::vector<std::string> unknown;    ///< header columns that are neither ARKit nor Live Link's own.
};

/// One line warning that `take` (read from `path`) lacks ARKit columns (read as 0), naming them
/// and the header's unknown columns (a renamed MouthSmilLeft shows as both); "" when none lack.
std::string livelink_column_warning(const Take& take, const std::string& path);

/// Reads a Live Link Face CSV, plain or gzip. Columns are found by header name, never by
/// position. Throws InvalidInput naming the file (and line) when it is not such a CSV: a column
/// named twice, a negative BlendShapeCount, a value outside [-0.5, 1.5] (values just outside
/// [0,1] are clamped and counted), no ARKit column at all (naming the unknown ones). Absent ARKit
/// columns read as 0 and are listed in `missing`, the header's unknown columns in `unknown`.
Take read_livelink(const std::string& path);

/// Parses Live Link Face CSV text; `name` is used in messages and as the take's name.
Take parse_livelink(const std::string& text, const std::string& name);

/// Returns every take (*.csv, *.csv.gz) in a folder, sorted by name. Throws IoError when the
/// folder is missing or holds none.
std::vector<std::string> list_takes(const std::string& dir);

/// Writes ARKit weights (#frames×52, arkit_names() order) as a Live Link Face CSV, a row per
/// frame at `fps` (frame r at r/fps s), the header and 63 columns of a real take
/// (BlendShapeCount 61: 52 shapes + 9 head/eye rotations, written 0), atomically. Values are
/// written in the shortest form that reads back to the same double.
void write_livelink(const std::string& path, const Eigen::MatrixXd& weights, double fps = 30);

/// Returns a take's timecode for `seconds` from 00:00:00: "HH:MM:SS:FF.mmm", FF the frame of
/// a 60 fps timebase and .mmm the thousandths of that frame, as Live Link Face writes them.
std::string livelink_timecode(double seconds);

/// Returns the seconds a "HH:MM:SS:FF[.mmm]" timecode stands for (60 fps timebase).
/// Throws InvalidInput naming the timecode when it is not one.
double livelink_seconds(const std::string& timecode);

}  // namespace mien
