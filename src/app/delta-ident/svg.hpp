#pragma once
// A line plot as a self-contained SVG file (no plotting library needed by delta-ident):
// axes with ticks, one polyline per series, a legend. Series longer than `max_points`
// are thinned by keeping every n-th point. Load-time code.
#include <string>
#include <vector>

namespace delta::ident {

struct Series {
  std::string name;
  std::string color;  ///< any SVG colour, e.g. "#1f77b4"
  std::vector<double> x, y;
};

/// Writes the plot; false if the file cannot be written.
bool write_svg_plot(const std::string& path, const std::string& title, const std::string& xlabel,
                    const std::string& ylabel, const std::vector<Series>& series, std::size_t max_points = 4000);

}  // namespace delta::ident
