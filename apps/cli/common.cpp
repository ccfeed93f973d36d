#include "common.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <fnmatch.h>
#include <iostream>
#include <map>
#include <set>
#include <stdexcept>
#include <unistd.h>

#include "mien/core/errors.h"
#include "mien/core/paths.h"
#include "mien/io/file.h"
#include "mien/io/portrait_csv.h"

namespace mien::cli {

std::string default_data_dir() { return mien::default_data_dir(); }

std::string facekit_dir(const std::string& data) { return data + "/ICT-FaceKit/FaceXModel"; }

std::vector<std::string> default_takes(const std::string& data) {
  return list_takes(data + "/LiveLinkFace-takes");
}

FaceKit load_kit(const std::string& data) {
  require_folder(facekit_dir(data), "the face kit of --data " + data + "; scripts/fetch-data fills data/");
  std::cerr << "loading face kit from " << facekit_dir(data) << " ...\n";
  return FaceKit::load(facekit_dir(data));
}

Layout marker_layout(const std::string& path) {
  Layout L = read_layout(path.empty() ? default_layout_dir() + "/markers.csv" : path);
  check_marker_layout(L);
  return L;
}

Layout portrait_layout(const std::string& path) {
  Layout L = read_layout(path.empty() ? default_layout_dir() + "/portrait.csv" : path);
  check_portrait_layout(L);
  return L;
}

std::string older_database_warning(const Database& db, const std::string& path) {
  const uint32_t f = db.propagation.format;
  if (db.propagation.empty() || f >= kPropagationFormat) return "";
  std::string takes;
  for (size_t t = 0; t < db.frames.take_names.size() && t < 4; ++t)
    takes += (t ? ", " : "") + db.frames.take_names[t];
  if (db.frames.take_names.size() > 4) takes += ", …";
  return older_propagation_format(path, f) + "; rebuild it with mien build-db --out " +
         path + " (--takes for takes other than the default; its takes: " + takes + ")";
}

Database open_database(const std::string& path) {
  Database db = load_database(path);
  static std::set<std::string> warned;
  if (const std::string w = older_database_warning(db, path); !w.empty() && warned.insert(path).second)
    std::cerr << "mien: warning: " << w << "\n";
  return db;
}

Take read_take(const std::string& path) {
  Take t = read_livelink(path);
  if (const std::string w = livelink_column_warning(t, path); !w.empty()) std::cerr << "mien: " << w << "\n";
  return t;
}

MotionFrames frames_of_takes(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                             const std::vector<std::string>& takes) {
  MotionFrames all;
  for (size_t i = 0; i < takes.size(); ++i) {
    const Take t = read_take(takes[i]);
    std::cerr << "  take " << t.name << ": " << t.weights.rows() << " frames";
    if (t.dropouts) std::cerr << ", " << t.dropouts << " drop-outs skipped";
    if (t.clamped) std::cerr << ", " << t.clamped << " values clamped to [0,1]";
    std::cerr << "\n";
    all.append(frames_from_take(kit, markers, portrait, t));
  }
  return all;
}

Eigen::MatrixXd portraits_for(const Database& db, const std::string& path) {
  Eigen::MatrixXd P = read_portraits(path);
  if (P.cols() != 2 * db.num_points())
    throw InvalidInput(path + ": portraits have " + std::to_string(P.cols() / 2) + " points, the database " +
                       std::to_string(db.num_points()));
  return P;
}

namespace {

namespace fs = std::filesystem;

enum class Role { input, input_folder, data_folder, output, output_folder };
struct Declared {
  Role role;
  std::vector<std::string> patterns;  // the folder roles only
};
// Declarations by option, and the implicit paths by subcommand (both filled at registration).
std::map<const CLI::Option*, Declared>& declared() {
  static std::map<const CLI::Option*, Declared> d;
  return d;
}
std::map<const CLI::App*, std::vector<PathsFn>>& implicit() {
  static std::map<const CLI::App*, std::vector<PathsFn>> d;
  return d;
}

// What an option names after parsing: the values given, else its default (e.g. --data).
std::vector<std::string> values_of(const CLI::Option* o) {
  std::vector<std::string> v;
  if (o->count() > 0) {
    for (const std::string& s : o->results())
      if (!s.empty()) v.push_back(s);
  } else if (!o->get_default_str().empty()) {
    v.push_back(o->get_default_str());
  }
  return v;
}

std::string option_name(const CLI::Option* o) {
  if (!o->get_lnames().empty()) return "--" + o->get_lnames()[0];
  return o->get_name();  // a positional: IMAGE, db
}

// Names that are outputs by the CLI's conventions: such an option must be declared.
bool looks_like_output(const std::string& lname) {
  static const std::set<std::string> names = {"json", "markdown", "plot", "plot-drags", "png", "svg"};
  return lname.rfind("out", 0) == 0 || lname.rfind("write-", 0) == 0 || names.count(lname);
}

bool exists(const std::string& p) {
  std::error_code ec;
  return fs::exists(fs::symlink_status(p, ec)) || fs::exists(p, ec);
}

bool matches(const std::vector<std::string>& patterns, const std::string& name) {
  for (const std::string& pat : patterns)
    if (fnmatch(pat.c_str(), name.c_str(), FNM_CASEFOLD) == 0) return true;
  return false;
}

CLI::Option* declare(CLI::Option* o, Declared d) {
  declared()[o] = std::move(d);
  return o;
}

}  // namespace

CLI::Option* input(CLI::Option* o) { return declare(o, {Role::input, {}}); }
CLI::Option* input_folder(CLI::Option* o, std::vector<std::string> patterns) {
  return declare(o, {Role::input_folder, std::move(patterns)});
}
CLI::Option* data_folder(CLI::Option* o) { return declare(o, {Role::data_folder, {}}); }
CLI::Option* output(CLI::Option* o) { return declare(o, {Role::output, {}}); }
CLI::Option* output_folder(CLI::Option* o, std::vector<std::string> patterns) {
  return declare(o, {Role::output_folder, std::move(patterns)});
}
void implicit_paths(CLI::App* c, PathsFn f) { implicit()[c].push_back(std::move(f)); }

void default_layout_inputs(std::vector<NamedPath>& inputs, const std::string& markers, const std::string& portrait) {
  inputs.push_back({"--markers-layout", markers.empty() ? default_layout_dir() + "/markers.csv" : markers});
  inputs.push_back({"--portrait-layout", portrait.empty() ? default_layout_dir() + "/portrait.csv" : portrait});
}

void refuse_outputs_over_inputs(const std::vector<NamedPath>& given_inputs, const std::vector<NamedPath>& given_outputs,
                                const std::vector<FolderFiles>& input_folders, const std::vector<FolderFiles>& folders) {
  // A folder input stands for the files directly in it (all of them, or those its patterns name).
  std::vector<NamedPath> inputs;
  auto add_folder = [&](const NamedPath& in, const std::vector<std::string>& patterns) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(in.path, ec))
      if (e.is_regular_file(ec) && (patterns.empty() || matches(patterns, e.path().filename().string())))
        inputs.push_back({in.option, e.path().string()});
  };
  for (const NamedPath& in : given_inputs) {
    if (in.path.empty()) continue;
    std::error_code ec;
    if (fs::is_directory(in.path, ec)) add_folder(in, {});
    else inputs.push_back(in);
  }
  for (const FolderFiles& f : input_folders)
    if (!f.folder.path.empty()) add_folder(f.folder, f.patterns);
  // A folder output stands for the files it may write: those already there (a link or a hard
  // link in it writes through to its target), and any output file named inside it.
  std::vector<NamedPath> outputs;
  for (const NamedPath& out : given_outputs)
    if (!out.path.empty()) outputs.push_back(out);
  const size_t files = outputs.size();  // the rest are files already in a folder output
  for (const FolderFiles& f : folders) {
    if (f.folder.path.empty()) continue;
    std::error_code ec;
    if (fs::is_directory(f.folder.path, ec))
      for (const auto& e : fs::directory_iterator(f.folder.path, ec))
        if (matches(f.patterns, e.path().filename().string()))
          outputs.push_back({f.folder.option + " " + f.folder.path + ", file", e.path().string()});
    for (const NamedPath& out : given_outputs) {
      if (out.path.empty()) continue;
      const fs::path p(out.path);
      if (matches(f.patterns, p.filename().string()) &&
          same_file(p.parent_path().empty() ? "." : p.parent_path().string(), f.folder.path))
        throw InvalidInput(out.option + " " + out.path + ": is also the output " + f.folder.option + " " +
                           f.folder.path + " (one would overwrite the other)");
    }
  }
  for (size_t i = 0; i < outputs.size(); ++i) {
    const NamedPath& out = outputs[i];
    for (const NamedPath& in : inputs) {
      // An input "x.csv" may be read from "x.csv.gz" (resolve_maybe_gz): both are the input.
      for (const std::string& p : {in.path, in.path + ".gz"})
        if ((p == in.path || exists(p)) && same_file(out.path, p))
          throw InvalidInput(out.option + " " + out.path + ": is also the input " + in.option + " " + p +
                             " (refusing to overwrite an input; write somewhere else)");
    }
    for (size_t j = 0; j < i && i < files; ++j)
      if (same_file(out.path, outputs[j].path))
        throw InvalidInput(out.option + " " + out.path + ": is also the output " + outputs[j].option +
                           " (one would overwrite the other)");
  }
}

void refuse_unwritable_outputs(const std::vector<NamedPath>& outputs, const std::vector<FolderFiles>& output_folders) {
  namespace fs = std::filesystem;
  std::error_code ec;
  // The nearest folder that exists on the way to `p` must be one we may write in.
  auto writable_from = [&](const NamedPath& o, fs::path p) {
    while (!p.empty() && !fs::exists(p, ec)) p = p.parent_path();
    if (p.empty()) p = ".";
    if (!fs::is_directory(p, ec)) throw InvalidInput(o.option + " " + o.path + ": " + p.string() + " is not a folder");
    if (::access(p.c_str(), W_OK | X_OK) != 0)
      throw InvalidInput(o.option + " " + o.path + ": cannot write in " + p.string());
    // access() says yes to root everywhere, /proc included, where no file can be made: a file
    // made and removed at once is the only sure test (before minutes of work).
    const std::string probe = (p / (".mien-write-test-" + std::to_string(::getpid()))).string();
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
    if (fd < 0) {
      const int err = errno;
      if (err != EEXIST)
        throw InvalidInput(o.option + " " + o.path + ": cannot write in " + p.string() + " (" + std::strerror(err) + ")");
    } else {
      ::close(fd);
      ::unlink(probe.c_str());
    }
  };
  for (const NamedPath& o : outputs) {
    if (o.path.empty()) continue;
    const fs::path p(o.path);
    if (fs::is_directory(p, ec)) throw InvalidInput(o.option + " " + o.path + ": is a directory, not a file");
    const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
    if (!fs::exists(dir, ec)) throw InvalidInput(o.option + " " + o.path + ": folder " + dir.string() + " does not exist");
    writable_from(o, dir);
  }
  for (const FolderFiles& f : output_folders) {
    if (f.folder.path.empty()) continue;
    const fs::path p(f.folder.path);
    if (fs::exists(p, ec) && !fs::is_directory(p, ec))
      throw InvalidInput(f.folder.option + " " + f.folder.path + ": is a file, not a folder");
    writable_from(f.folder, p);
  }
}

void guard_outputs(CLI::App& app) {
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    std::vector<std::pair<const CLI::Option*, Declared>> decl;
    for (const CLI::Option* o : sub->get_options()) {
      const auto it = declared().find(o);
      if (it != declared().end()) {
        decl.emplace_back(o, it->second);
        continue;
      }
      for (const std::string& l : o->get_lnames())
        if (looks_like_output(l))
          throw std::logic_error("mien " + sub->get_name() + ": --" + l +
                                 " names an output but is not declared (output() in apps/cli/common.h)");
    }
    const std::vector<PathsFn> more = implicit()[sub];
    sub->parse_complete_callback([decl, more] {
      std::vector<NamedPath> inputs, outputs;
      std::vector<FolderFiles> in_folders, out_folders;
      for (const auto& [o, d] : decl)
        for (const std::string& v : values_of(o)) {
          const NamedPath np{option_name(o), v};
          switch (d.role) {
            case Role::input: inputs.push_back(np); break;
            case Role::input_folder: in_folders.push_back({np, d.patterns}); break;
            case Role::data_folder:
              in_folders.push_back({{np.option + " (face kit)", facekit_dir(v)}, {}});
              in_folders.push_back({{np.option + " (takes)", v + "/LiveLinkFace-takes"}, {"*.csv", "*.csv.gz"}});
              break;
            case Role::output: outputs.push_back(np); break;
            case Role::output_folder: out_folders.push_back({np, d.patterns}); break;
          }
        }
      for (const PathsFn& f : more) f(inputs, outputs);
      refuse_outputs_over_inputs(inputs, outputs, in_folders, out_folders);
      refuse_unwritable_outputs(outputs, out_folders);
    });
  }
}

void progress(const std::string& label, long i, long n) {
  static bool tty = isatty(2);
  if (!tty) {
    if (i == n) std::fprintf(stderr, "%s: %ld/%ld\n", label.c_str(), i, n);
    return;
  }
  std::fprintf(stderr, "\r%s: %ld/%ld", label.c_str(), i, n);
  if (i == n) std::fprintf(stderr, "\n");
}

std::string closest_name(const std::string& given, const std::vector<std::string>& candidates) {
  auto lower = [](std::string x) {
    for (char& c : x) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return x;
  };
  const std::string a = lower(given);
  std::string best;
  size_t best_d = std::max<size_t>(1, (a.size() + 2) / 3) + 1;  // 1 slip in 3 letters, 2 in 5
  for (const std::string& cand : candidates) {
    const std::string b = lower(cand);
    // Edit distance with swapped neighbours as one slip (sovle -> solve), by the full table.
    std::vector<std::vector<size_t>> d(a.size() + 1, std::vector<size_t>(b.size() + 1));
    for (size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
    for (size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
    for (size_t i = 1; i <= a.size(); ++i)
      for (size_t j = 1; j <= b.size(); ++j) {
        d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] != b[j - 1])});
        if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    if (d[a.size()][b.size()] < best_d) best_d = d[a.size()][b.size()], best = cand;
  }
  return best;
}

namespace {

// "-3", "-0.5", "-.5e2", "-0.5,0.2": a negative value (or a list starting with one) given as an
// option's value, not an option. CLI11's own rule: a dash then a digit or a dot is a value (mien
// has no single-digit short options).
bool is_number(const std::string& s) {
  return s.size() >= 2 && s[0] == '-' && (std::isdigit(static_cast<unsigned char>(s[1])) || s[1] == '.');
}

}  // namespace

std::vector<std::string> join_dash_values(int argc, const char* const* argv) {
  std::vector<std::string> out;
  for (int i = 0; i < argc; ++i) {
    const std::string tok = argv[i];
    // --facing's values -z and -x and --up's -y, -z, -x (as their --help lists them) look like short options.
    const std::string next = i + 1 < argc ? argv[i + 1] : "";
    if ((tok == "--facing" && (next == "-z" || next == "-x")) || (tok == "--up" && (next == "-y" || next == "-z" || next == "-x"))) {
      out.push_back(tok + "=" + argv[++i]);
      continue;
    }
    out.push_back(tok);
  }
  return out;
}

void check_command_line(CLI::App& app, int argc, const char* const* argv) {
  if (argc < 2 || argv[1][0] == '-') return;  // mien --help, --version: CLI11's own
  const std::string word = argv[1];
  std::vector<std::string> commands;
  CLI::App* sub = nullptr;
  for (CLI::App* c : app.get_subcommands([](CLI::App*) { return true; })) {
    commands.push_back(c->get_name());
    if (c->get_name() == word) sub = c;
  }
  if (!sub) {
    const std::string near = closest_name(word, commands);
    throw InvalidInput("unknown command '" + word + "'" +
                       (near.empty() ? "; run 'mien --help' for the commands" : "; did you mean '" + near + "'?"));
  }
  std::vector<std::string> names;
  for (const CLI::Option* o : sub->get_options())
    for (const std::string& n : o->get_lnames()) names.push_back("--" + n);
  for (int i = 2; i < argc; ++i) {
    const std::string tok = argv[i];
    if (tok == "--") break;  // the rest are values
    if (tok.size() < 2 || tok[0] != '-' || is_number(tok)) continue;
    const std::string name = tok.rfind("--", 0) == 0 ? tok.substr(0, tok.find('=')) : tok.substr(0, 2);
    if (sub->get_option_no_throw(name)) continue;
    const std::string near = closest_name(name, names);
    throw InvalidInput("unknown option '" + name + "'" + (near.empty() ? "" : "; did you mean '" + near + "'?") +
                       " (see 'mien " + word + " --help')");
  }
}

std::vector<int> parse_int_list(const std::string& s, const std::string& what) {
  std::vector<int> out;
  for (double d : parse_double_list(s, what)) {
    if (d != static_cast<int>(d)) throw InvalidInput(what + ": '" + s + "' is not a list of integers");
    out.push_back(static_cast<int>(d));
  }
  return out;
}

std::vector<double> parse_double_list(const std::string& s, const std::string& what) {
  std::vector<double> out;
  size_t p = 0;
  while (p <= s.size() && !s.empty()) {
    size_t c = s.find(',', p);
    std::string f = s.substr(p, c == std::string::npos ? std::string::npos : c - p);
    double v;
    auto [q, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
    if (ec != std::errc() || q != f.data() + f.size()) throw InvalidInput(what + ": bad number '" + f + "'");
    out.push_back(v);
    if (c == std::string::npos) break;
    p = c + 1;
  }
  return out;
}

std::vector<std::string> parse_name_list(const std::string& s, const std::string& what) {
  std::vector<std::string> out;
  for (size_t b = 0, e; b <= s.size(); b = e + 1) {
    e = std::min(s.find(',', b), s.size());
    out.push_back(s.substr(b, e - b));
    if (out.back().empty()) throw InvalidInput(what + ": '" + s + "' has an empty name");
  }
  return out;
}

}  // namespace mien::cli
