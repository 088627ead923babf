#include <formations/render/plots.h>
#include <formations/render/scene.h>

#include "process.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace formations::render {
namespace {

constexpr double kDegreesPerRadian = 57.29577951308232;

struct Series {
  std::string id;
  bool leader = false;
  int colourIndex = 0;
  std::string rows;  // "t x y err_pos err_theta_deg\n"…
  std::size_t count = 0;
};

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::stringstream in(line);
  while (std::getline(in, field, ',')) {
    if (!field.empty() && field.back() == '\r') field.pop_back();
    fields.push_back(field);
  }
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

bool parseNumber(const std::string& text, double& value) {
  if (text.empty() || text == "nan" || text == "NaN") {
    value = std::nan("");
    return true;
  }
  char* end = nullptr;
  errno = 0;
  value = std::strtod(text.c_str(), &end);
  return end != text.c_str() && *end == '\0';
}

std::string hexColour(const Rgb& c) {
  char buffer[16];
  auto byte = [](float v) { return static_cast<int>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f)); };
  std::snprintf(buffer, sizeof buffer, "#%02x%02x%02x", byte(c.r), byte(c.g), byte(c.b));
  return buffer;
}

// A gnuplot single-quoted string.
std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "''";
    else out += c;
  }
  return out + "'";
}

ToolResult bad(const std::string& message) {
  ToolResult r;
  r.status = ToolStatus::kBadInput;
  r.message = message;
  return r;
}

}  // namespace

ToolResult makePlots(const PlotOptions& options) {
  namespace fs = std::filesystem;
  const std::string gnuplot = findProgram(options.gnuplot);
  if (gnuplot.empty()) {
    ToolResult r;
    r.status = ToolStatus::kToolMissing;
    r.message = "plots skipped: '" + options.gnuplot + "' is not on PATH (install the Debian package gnuplot-nox)";
    return r;
  }
  std::ifstream in(options.csvPath);
  if (!in) return bad("plots: cannot read telemetry file " + options.csvPath);
  std::string line;
  if (!std::getline(in, line)) return bad("plots: telemetry file " + options.csvPath + " is empty");
  const std::vector<std::string> header = splitCsv(line);
  std::map<std::string, std::size_t> column;
  for (std::size_t i = 0; i < header.size(); ++i) column[header[i]] = i;
  for (const char* name : {"t", "id", "role", "x", "y", "err_pos", "err_theta"}) {
    if (column.count(name) == 0) {
      return bad("plots: " + options.csvPath + " line 1: missing column '" + name +
                 "' (expected step,t,id,role,mode,x,y,theta,u,K,d,p,q,err_pos,err_theta)");
    }
  }
  const std::size_t cT = column["t"], cId = column["id"], cRole = column["role"], cX = column["x"], cY = column["y"],
                    cE = column["err_pos"], cTh = column["err_theta"];
  std::vector<Series> series;
  std::map<std::string, std::size_t> byId;
  for (std::size_t lineNo = 2; std::getline(in, line); ++lineNo) {
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> f = splitCsv(line);
    if (f.size() < header.size()) {
      return bad("plots: " + options.csvPath + " line " + std::to_string(lineNo) + ": " + std::to_string(f.size()) +
                 " fields, the header has " + std::to_string(header.size()));
    }
    double v[5];
    const std::size_t cols[5] = {cT, cX, cY, cE, cTh};
    for (int k = 0; k < 5; ++k) {
      if (!parseNumber(f[cols[k]], v[k]) || (k < 3 && !std::isfinite(v[k]))) {
        return bad("plots: " + options.csvPath + " line " + std::to_string(lineNo) + ", column '" + header[cols[k]] +
                   "': not a number: '" + f[cols[k]] + "'");
      }
    }
    const std::string& id = f[cId];
    auto it = byId.find(id);
    if (it == byId.end()) {
      Series s;
      s.id = id;
      s.leader = id == "leader" || f[cRole] == "leader";
      // Colour follower fN as the renderer does: followerColour(N).
      s.colourIndex = static_cast<int>(series.size());
      if (id.size() > 1 && id[0] == 'f' && id.find_first_not_of("0123456789", 1) == std::string::npos) {
        s.colourIndex = std::atoi(id.c_str() + 1);
      }
      it = byId.emplace(id, series.size()).first;
      series.push_back(std::move(s));
    }
    Series& s = series[it->second];
    char row[160];
    auto num = [](double x) { return std::isfinite(x) ? x : std::nan(""); };
    std::snprintf(row, sizeof row, "%.9g %.9g %.9g %.9g %.9g\n", v[0], v[1], v[2], num(v[3]), num(v[4]) * kDegreesPerRadian);
    s.rows += row;
    ++s.count;
  }
  if (series.empty()) return bad("plots: " + options.csvPath + " has a header but no rows");

  std::error_code ec;
  const fs::path out(options.outDir);
  const fs::path data = out / "plot_data";
  fs::create_directories(data, ec);
  if (ec) return bad("plots: cannot create " + data.string() + ": " + ec.message());
  for (Series& s : series) {
    std::ofstream file(data / (s.id + ".dat"));
    file << "# t[s] x[m] y[m] err_pos[m] err_theta[deg]\n" << s.rows;
    if (!file) return bad("plots: cannot write " + (data / (s.id + ".dat")).string());
  }

  int followers = 0;
  for (const Series& s : series) followers += s.leader ? 0 : 1;
  const std::string prefix = options.title.empty() ? std::string() : options.title + ": ";
  std::ostringstream gp;
  gp << "# Generated by formations::render::makePlots from " << options.csvPath << "\n"
     << "set terminal pngcairo size " << options.width << "," << options.height
     << " enhanced font 'DejaVu Sans,11' linewidth 1.4\n"
     << "set grid lc rgb '#d8d8d8' lt 1\nset border lc rgb '#404040'\n"
     << "set key " << (followers > 12 ? "off" : "outside right top") << "\n"
     << "set mxtics\nset mytics\n";
  auto followerPlot = [&](int column, const char* what) {
    std::string cmd = "plot ";
    bool first = true;
    for (const Series& s : series) {
      if (s.leader) continue;
      cmd += std::string(first ? "" : ", \\\n     ") + quote((data / (s.id + ".dat")).string()) + " using 1:" +
             std::to_string(column) + " with lines lc rgb '" +
             hexColour(followerColour(static_cast<std::size_t>(std::max(0, s.colourIndex)))) + "' title " + quote(s.id);
      first = false;
    }
    (void)what;
    return cmd + "\n";
  };
  std::vector<std::string> outputs;
  if (followers > 0 && std::isfinite(options.markTime)) {
    // A dashed line across each error plot at the marked time, labelled just left of it.
    char t[32];
    std::snprintf(t, sizeof t, "%.17g", options.markTime);
    gp << "set arrow 1 from " << t << ", graph 0 to " << t << ", graph 1 nohead dt 2 lw 1.2 lc rgb '#404040'\n"
       << "set label 1 " << quote(options.markLabel) << " at " << t
       << ", graph 0.95 right offset -0.6,0 tc rgb '#404040'\n";
  }
  if (followers > 0) {
    outputs.push_back((out / "err_pos.png").string());
    gp << "set output " << quote(outputs.back()) << "\n"
       << "set title " << quote(prefix + "position error of each follower") << "\n"
       << "set xlabel 't [s]'\nset ylabel 'position error [m]'\nset yrange [0:*]\n"
       << followerPlot(4, "err_pos");
    outputs.push_back((out / "err_theta.png").string());
    gp << "set output " << quote(outputs.back()) << "\n"
       << "set title " << quote(prefix + "heading error of each follower") << "\n"
       << "set xlabel 't [s]'\nset ylabel 'heading error [deg]'\nset yrange [*:*]\n"
       << followerPlot(5, "err_theta");
  }
  outputs.push_back((out / "paths.png").string());
  gp << "unset arrow 1\nunset label 1\n";
  gp << "set output " << quote(outputs.back()) << "\n"
     << "set title " << quote(prefix + "paths (top view)") << "\n"
     << "set xlabel 'x [m]'\nset ylabel 'y [m]'\nset size ratio -1\nset yrange [*:*]\nplot ";
  bool first = true;
  for (const Series& s : series) {
    const std::string file = quote((data / (s.id + ".dat")).string());
    const std::string colour =
        s.leader ? hexColour(leaderColour()) : hexColour(followerColour(static_cast<std::size_t>(std::max(0, s.colourIndex))));
    gp << (first ? "" : ", \\\n     ") << file << " using 2:3 with lines lw " << (s.leader ? 2.4 : 1.2) << " lc rgb '"
       << colour << "' title " << quote(s.id) << ", \\\n     " << file
       << " every ::0::0 using 2:3 with points pt 6 ps 1.1 lc rgb '" << colour << "' notitle";
    first = false;
  }
  gp << "\nunset output\n";
  const fs::path script = out / "plots.gp";
  {
    std::ofstream file(script);
    file << gp.str();
    if (!file) return bad("plots: cannot write " + script.string());
  }
  const fs::path log = out / "gnuplot.log";
  fs::remove(log, ec);
  std::string error;
  const int status = detail::runProcess(gnuplot, {script.string()}, log.string(), error);
  ToolResult result;
  if (status != 0) {
    result.status = ToolStatus::kFailed;
    result.message = "gnuplot failed (" + (error.empty() ? "exit status " + std::to_string(status) : error) +
                     "); see " + log.string() + " and " + script.string();
    return result;
  }
  for (const std::string& o : outputs) {
    if (!fs::exists(o, ec)) {
      result.status = ToolStatus::kFailed;
      result.message = "gnuplot did not write " + o + "; see " + log.string();
      return result;
    }
  }
  result.outputs = outputs;
  result.message = "plots written: " + (out / "err_pos.png").string() + ", err_theta.png, paths.png";
  if (followers == 0) result.message = "plots written: " + outputs.back() + " (no followers in the telemetry)";
  return result;
}

}  // namespace formations::render
