#pragma once
// A small SVG plot writer for `atlas report`: one pair of linear axes with
// ticks and labels, a title, a legend, scatter points, bars, and filled
// rectangles in data coordinates drawn behind the data (a grid of class
// colours: the decision regions of a classifier). SVG rather than PNG: text,
// no dependency, diffs in review, and any browser or Inkscape shows it.
//
// Output is well-formed XML (every text escaped); each scatter point is one
// <circle class="point">, each bar one <rect class="bar">, each background
// cell one <rect class="region">, so tests and scripts can count them.

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ta::tools {

// Background cells: cell (i, j) covers [x0 + i dx, x0 + (i+1) dx) x
// [y0 + j dy, y0 + (j+1) dy); cells[j * nx + i] is an index into `colours`,
// or -1 for none.
struct ColourGrid {
  double x0 = 0, y0 = 0, dx = 1, dy = 1;
  std::size_t nx = 0, ny = 0;
  std::vector<int> cells;
  std::vector<std::string> colours;
  double opacity = 0.25;
};

class SvgPlot {
 public:
  SvgPlot(std::string title, std::string x_label, std::string y_label, int width_px = 640,
          int height_px = 440);

  // Axis ranges; without them each axis spans the data (and 0 for bars),
  // widened to whole ticks.
  void setXRange(double lo, double hi);
  void setYRange(double lo, double hi);

  // One legend entry, its points as (x, y) in data units.
  void addPoints(const std::string& label, const std::string& colour,
                 const std::vector<std::pair<double, double>>& xy);
  // One legend entry, a bar [x0, x1] x [0, height] per element.
  struct Bar {
    double x0 = 0, x1 = 0, height = 0;
  };
  void addBars(const std::string& label, const std::string& colour, const std::vector<Bar>& bars);
  // A layer drawn under the grid lines and data, after the layers added
  // before it (a DEM, then class cells over it); cells outside the axis
  // ranges are clipped.
  void addBackground(ColourGrid grid);
  // A line of small text under the plot (a source, a note).
  void setNote(std::string note);

  // The document. Precondition: nothing non-finite was added.
  std::string svg() const;

 private:
  struct Series {
    std::string label, colour;
    std::vector<std::pair<double, double>> points;
    std::vector<Bar> bars;
  };
  std::pair<double, double> range(bool x) const;

  std::string title_, x_label_, y_label_, note_;
  int width_, height_;
  std::optional<std::pair<double, double>> x_range_, y_range_;
  std::vector<Series> series_;
  std::vector<ColourGrid> backgrounds_;
};

// Colours of the three terrain classes (flat, hill, obstacles) in every
// report picture, colour-blind safe (Okabe-Ito), and of unclassified
// submaps: web/src/class_colours.json's, the web viewer's too.
const std::vector<std::string>& classColours();
const std::string& unclassifiedColour();

// Escapes & < > " ' for XML text and attribute values.
std::string xmlEscape(const std::string& text);

}  // namespace ta::tools
