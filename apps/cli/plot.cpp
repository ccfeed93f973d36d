#include "plot.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "mien/core/errors.h"

namespace mien::cli {

void plot_png(const std::string& png, const std::vector<Series>& series, const PlotOptions& opt) {
  namespace fs = std::filesystem;
  const std::string base = png + ".tmp";
  std::string script = "set terminal pngcairo size 900,560 font 'Sans,11'\nset output '" + base + "'\n";
  script += "set title '" + opt.title + "'\nset xlabel '" + opt.xlabel + "'\nset ylabel '" + opt.ylabel + "'\n";
  script += "set grid\nset key " + opt.key + "\n";
  if (opt.logx) script += "set logscale x\n";
  if (opt.logy) script += "set logscale y\n";
  if (opt.xmax > 0) script += "set xrange [0:" + std::to_string(opt.xmax) + "]\n";
  script += "plot ";
  for (size_t s = 0; s < series.size(); ++s) {
    const std::string dat = png + "." + std::to_string(s) + ".dat";
    std::ofstream d(dat);
    for (size_t i = 0; i < series[s].x.size(); ++i) d << series[s].x[i] << " " << series[s].y[i] << "\n";
    script += (s ? ", '" : "'") + dat + "' with linespoints lw 2 pt 7 ps 0.5 title '" + series[s].name + "'";
  }
  script += "\n";
  const std::string gp = png + ".gp";
  std::ofstream(gp) << script;
  const int rc = std::system(("gnuplot '" + gp + "' 2>/dev/null").c_str());
  for (size_t s = 0; s < series.size(); ++s) fs::remove(png + "." + std::to_string(s) + ".dat");
  fs::remove(gp);
  if (rc != 0 || !fs::exists(base)) {
    fs::remove(base);
    throw IoError(png + ": gnuplot failed or is missing (scripts/setup installs gnuplot-nox)");
  }
  fs::rename(base, png);
}

}  // namespace mien::cli
