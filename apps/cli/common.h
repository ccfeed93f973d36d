#pragma once
// What several subcommands share: where the default data lives, loading it, progress lines.
#include <string>
#include <vector>

#include "mien/database/database.h"
#include "mien/facekit/facekit.h"
#include "mien/io/layout.h"
#include "mien/io/livelink.h"

namespace mien::cli {

/// The default data folder (mien::default_data_dir: $MIEN_DATA, beside the executable, the source tree).
std::string default_data_dir();
/// The face kit folder inside a data folder.
std::string facekit_dir(const std::string& data);
/// Every take (*.csv, *.csv.gz) in data/LiveLinkFace-takes, sorted by name.
std::vector<std::string> default_takes(const std::string& data);
/// Loads the face kit, saying so on stderr (it takes a second or two).
FaceKit load_kit(const std::string& data);
/// Reads the default (or given) layouts.
Layout marker_layout(const std::string& path = "");
Layout portrait_layout(const std::string& path = "");
/// Builds the motion frames of several takes.
MotionFrames frames_of_takes(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                             const std::vector<std::string>& takes);
/// Reads a portrait CSV and checks it has the database's number of points.
Eigen::MatrixXd portraits_for(const Database& db, const std::string& path);
/// A progress line on stderr ("label: i/n"), overwritten in place.
void progress(const std::string& label, long i, long n);
/// A file a command reads or writes, with the option that named it (for messages).
struct NamedPath {
  std::string option;  ///< e.g. "--db".
  std::string path;    ///< empty: the option was not given (skipped).
};
/// Throws InvalidInput when an output is one of the inputs (the same file through any link or
/// spelling, or the .gz an input resolves to) or two outputs are the same file: every command
/// calls it before writing, so `--out-weights my.db` cannot replace the database.
void refuse_outputs_over_inputs(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs);

/// Parses "a,b,c" into integers; throws InvalidInput naming `what` on a bad entry.
std::vector<int> parse_int_list(const std::string& s, const std::string& what);
/// Parses "a,b,c" into doubles.
std::vector<double> parse_double_list(const std::string& s, const std::string& what);

}  // namespace mien::cli
