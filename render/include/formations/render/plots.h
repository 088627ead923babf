#pragma once
/// @file
/// Error and path plots (as in the paper's Figs. 4–6) from telemetry, drawn by gnuplot.
#include <formations/render/tool_result.h>

#include <limits>
#include <string>

namespace formations::render {

/// Settings of makePlots().
struct PlotOptions {
  std::string csvPath;  ///< telemetry CSV: step,t,id,role,mode,x,y,theta,u,K,d,p,q,err_pos,err_theta
  std::string outDir;   ///< where err_pos.png, err_theta.png, paths.png (and the gnuplot inputs) go
  std::string title;    ///< prefix of the plot titles, e.g. the scenario name; may be empty
  int width = 1000;     ///< PNG width, pixels
  int height = 620;     ///< PNG height, pixels
  std::string gnuplot = "gnuplot";  ///< program name or path
  /// A time to mark on the error plots with a dashed vertical line and `markLabel`, s (NaN: none);
  /// the demo marks the formation time.
  double markTime = std::numeric_limits<double>::quiet_NaN();
  std::string markLabel = "in formation";  ///< label beside the mark
};

/// Writes per-follower position error vs time (err_pos.png), heading error vs time
/// (err_theta.png, degrees) and the top view of all paths (paths.png) with gnuplot's pngcairo
/// terminal, in the renderer's follower colours; both error plots mark `markTime` when it is finite. The script and data go to OUT/plots.gp and
/// OUT/plot_data/. A missing gnuplot gives kToolMissing; a malformed CSV gives kBadInput naming
/// the file, line and column.
ToolResult makePlots(const PlotOptions& options);

}  // namespace formations::render
