#pragma once
// What several subcommands share: where the default data lives, loading it, progress lines.
#include <cstdio>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "mien/database/database.h"
#include "mien/facekit/facekit.h"
#include "mien/io/layout.h"
#include "mien/io/livelink.h"
#include "mien/io/path.h"

namespace mien::cli {

/// `mien --help`'s list of commands: each by the first line of its description (its summary; the
/// rest is for `mien CMD --help`).
class SummaryFormatter : public CLI::Formatter {
 public:
  std::string make_subcommand(const CLI::App* sub) const override {
    const std::string& d = sub->get_description();
    std::stringstream out;
    CLI::detail::format_help(out, sub->get_display_name(true), d.substr(0, d.find('\n')), column_width_);
    return out.str();
  }
};

/// CLI::Range for a real value, its bounds written as numbers are ("1 to 240", not CLI11's
/// "1.000000 to 240.000000").
inline CLI::Validator real_range(double lo, double hi) {
  auto num = [](double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", x);
    return std::string(b);
  };
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        double v = 0;
        if (!CLI::detail::lexical_cast(s, v)) return "'" + s + "' is not a number";
        if (!(v >= lo && v <= hi)) return "Value " + s + " not in range " + num(lo) + " to " + num(hi);
        return {};
      },
      "[" + num(lo) + " - " + num(hi) + "]");
}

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
/// Loads a database (load_database). One written by an older mien, whose motion propagation is of
/// an older format (PropagationModel::format < kPropagationFormat), is used as it is, with one
/// warning on stderr (once per path): what its propagation lacks and the build-db line that
/// rebuilds it.
Database open_database(const std::string& path);
/// That warning for a database read from `path` ("" when it is of this mien's format).
std::string older_database_warning(const Database& db, const std::string& path);
/// Reads a Live Link Face take, warning on stderr (one line) when ARKit columns are missing.
Take read_take(const std::string& path);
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

// Output ≠ input, declared once per option. Each subcommand marks, where it adds them, the options
// that name files: input(), output(), output_folder(). guard_outputs (main.cpp, after every
// register_*) gives each subcommand one check that runs after parsing and before its callback: an
// output that is one of the inputs (the same file through any spelling, link or hard link, or the
// .gz an input resolves to; a folder input stands for the files directly in it) or two outputs
// that are the same file exit 2 before anything is read or written. So `--out-weights my.db`
// cannot replace the database, and a new command gets the check by declaring its options.

/// Each value of `o` names a file the command reads (a folder: every file directly in it).
CLI::Option* input(CLI::Option* o);
/// `o` names a folder the command reads the files matching `patterns` from (photo --frames).
CLI::Option* input_folder(CLI::Option* o, std::vector<std::string> patterns);
/// `o` is --data: the face kit's files and the takes (LiveLinkFace-takes/*.csv[.gz]) are inputs,
/// not the folder's other files (an output such as DATA/mien.db may be written again).
CLI::Option* data_folder(CLI::Option* o);
/// Each value of `o` names a file the command writes.
CLI::Option* output(CLI::Option* o);
/// `o` names a folder the command writes files into; `patterns` (fnmatch, e.g. "*.obj") are the
/// names it may write there.
CLI::Option* output_folder(CLI::Option* o, std::vector<std::string> patterns);
/// Paths no option names, known after parsing: defaults (the takes of --data, layouts/*.csv) and
/// outputs derived from an option (animate's OUT_face1.glb). Called by the check, before it compares.
using PathsFn = std::function<void(std::vector<NamedPath>& inputs, std::vector<NamedPath>& outputs)>;
void implicit_paths(CLI::App* c, PathsFn f);
/// Installs the check on every subcommand of `app`. Throws std::logic_error when an option named
/// like an output (--out*, --write-*, --json, --markdown, --plot, --png, --svg …) is not declared,
/// so a command cannot forget its outputs (the CLI tests run every command).
void guard_outputs(CLI::App& app);
/// A folder and the names (fnmatch patterns, case-insensitive) of the files in it that count.
struct FolderFiles {
  NamedPath folder;
  std::vector<std::string> patterns;
};
/// The check itself (what guard_outputs runs): throws InvalidInput naming both options.
void refuse_outputs_over_inputs(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs,
                                const std::vector<FolderFiles>& input_folders = {},
                                const std::vector<FolderFiles>& output_folders = {});
/// Also run by guard_outputs, before any work, so a command with several outputs does not write
/// some and then fail on another: every output file's folder exists and may be written in and
/// the file is not a folder; an output folder is not a file and can be made. Throws InvalidInput
/// naming the option. (A disk that fills up midway still fails midway.)
void refuse_unwritable_outputs(const std::vector<NamedPath>& outputs, const std::vector<FolderFiles>& output_folders);
/// The default layouts a command reads when `markers`/`portrait` (its --*-layout values) are empty.
void default_layout_inputs(std::vector<NamedPath>& inputs, const std::string& markers, const std::string& portrait);

/// The candidate nearest `given` by edit distance (case-insensitive), if it is near enough to be a
/// slip (about one letter in three wrong or two swapped, at least one), else "". For "did you mean" hints.
std::string closest_name(const std::string& given, const std::vector<std::string>& candidates);

/// The command line with "--facing -z" (an option value starting with '-', which CLI11 and
/// check_command_line would take for an option) written "--facing=-z".
std::vector<std::string> join_dash_values(int argc, const char* const* argv);

/// Checks the words of a command line before CLI11 parses it, so a slip gets a message that names
/// it: an unknown command ("unknown command 'sovle'; did you mean 'solve'?") or an option the
/// command does not have (named with the command). Throws InvalidInput; the caller prints it.
void check_command_line(CLI::App& app, int argc, const char* const* argv);

/// Parses "a,b,c" into integers; throws InvalidInput naming `what` on a bad entry.
std::vector<int> parse_int_list(const std::string& s, const std::string& what);
/// Parses "a,b,c" into doubles.
std::vector<double> parse_double_list(const std::string& s, const std::string& what);
/// Parses "a,b,c" into names; throws InvalidInput naming `what` on an empty one ("a,,b", "").
std::vector<std::string> parse_name_list(const std::string& s, const std::string& what);

}  // namespace mien::cli
