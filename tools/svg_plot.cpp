#include "svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "class_colours.hpp"

namespace ta::tools {
namespace {

constexpr double kLeft = 70, kRight = 150, kTop = 40, kBottom = 60;  // margins, px

// A step of 1, 2 or 5 times a power of ten giving about `target` ticks.
double niceStep(double span, int target) {
  if (!(span > 0)) return 1;
  const double raw = span / target;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * p >= raw) return m * p;
  }
  return 10 * p;
}

std::string svgNum(double v) {
  char s[32];
  std::snprintf(s, sizeof s, "%.2f", v);
  return s;
}

std::string tickLabel(double v, double step) {
  char s[32];
  const int decimals = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  std::snprintf(s, sizeof s, "%.*f", std::min(decimals, 6), std::abs(v) < step * 1e-6 ? 0.0 : v);
  return s;
}

}  // namespace

std::string xmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

const std::vector<std::string>& classColours() {
  static const std::vector<std::string> colours = {kFlatColour, kHillColour, kObstaclesColour};
  return colours;
}

const std::string& unclassifiedColour() {
  static const std::string colour = kUnclassifiedColour;
  return colour;
}

SvgPlot::SvgPlot(std::string title, std::string x_label, std::string y_label, int width_px,
                 int height_px)
    : title_(std::move(title)),
      x_label_(std::move(x_label)),
      y_label_(std::move(y_label)),
      width_(width_px),
      height_(height_px) {}

void SvgPlot::setXRange(double lo, double hi) {
  x_range_ = {lo, hi};
}
void SvgPlot::setYRange(double lo, double hi) {
  y_range_ = {lo, hi};
}

void SvgPlot::addPoints(const std::string& label, const std::string& colour,
                        const std::vector<std::pair<double, double>>& xy) {
  series_.push_back({label, colour, xy, {}});
}

void SvgPlot::addBars(const std::string& label, const std::string& colour,
                      const std::vector<Bar>& bars) {
  series_.push_back({label, colour, {}, bars});
}

void SvgPlot::addBackground(ColourGrid grid) {
  backgrounds_.push_back(std::move(grid));
}
void SvgPlot::setNote(std::string note) {
  note_ = std::move(note);
}

std::pair<double, double> SvgPlot::range(bool x) const {
  if (x && x_range_) return *x_range_;
  if (!x && y_range_) return *y_range_;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& s : series_) {
    for (const auto& [px, py] : s.points) {
      lo = std::min(lo, x ? px : py);
      hi = std::max(hi, x ? px : py);
    }
    for (const auto& b : s.bars) {
      lo = std::min(lo, x ? b.x0 : 0.0);
      hi = std::max(hi, x ? b.x1 : b.height);
    }
  }
  if (!(lo <= hi)) return {0, 1};
  if (hi - lo < 1e-12) {
    lo -= 0.5;
    hi += 0.5;
  }
  const double step = niceStep(hi - lo, 5);
  return {std::floor(lo / step) * step, std::ceil(hi / step) * step};
}

std::string SvgPlot::svg() const {
  const auto [x0, x1] = range(true);
  const auto [y0, y1] = range(false);
  const double pw = width_ - kLeft - kRight, ph = height_ - kTop - kBottom;
  const auto sx = [&](double x) { return kLeft + (x - x0) / (x1 - x0) * pw; };
  const auto sy = [&](double y) { return kTop + ph - (y - y0) / (y1 - y0) * ph; };
  std::string o;
  o += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  o += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + std::to_string(width_) +
       "\" height=\"" + std::to_string(height_) + "\" viewBox=\"0 0 " + std::to_string(width_) +
       " " + std::to_string(height_) + "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  o += "<title>" + xmlEscape(title_) + "</title>\n";
  o += "<rect x=\"0\" y=\"0\" width=\"" + std::to_string(width_) + "\" height=\"" +
       std::to_string(height_) + "\" fill=\"white\"/>\n";
  o += "<text x=\"" + svgNum(kLeft + pw / 2) +
       "\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">" + xmlEscape(title_) + "</text>\n";
  o += "<defs><clipPath id=\"plot\"><rect x=\"" + svgNum(kLeft) + "\" y=\"" + svgNum(kTop) +
       "\" width=\"" + svgNum(pw) + "\" height=\"" + svgNum(ph) + "\"/></clipPath></defs>\n";

  for (const ColourGrid& g : backgrounds_) {
    o += "<g clip-path=\"url(#plot)\" fill-opacity=\"" + svgNum(g.opacity) + "\">\n";
    for (std::size_t j = 0; j < g.ny; ++j) {
      for (std::size_t i = 0; i < g.nx; ++i) {
        const int c = j * g.nx + i < g.cells.size() ? g.cells[j * g.nx + i] : -1;
        if (c < 0 || static_cast<std::size_t>(c) >= g.colours.size()) continue;
        const double cx0 = g.x0 + static_cast<double>(i) * g.dx,
                     cy0 = g.y0 + static_cast<double>(j) * g.dy;
        const double left = sx(cx0), right = sx(cx0 + g.dx), top = sy(cy0 + g.dy), bottom = sy(cy0);
        o += "<rect class=\"region\" x=\"" + svgNum(left) + "\" y=\"" + svgNum(top) +
             "\" width=\"" + svgNum(right - left) + "\" height=\"" + svgNum(bottom - top) +
             "\" fill=\"" + xmlEscape(g.colours[static_cast<std::size_t>(c)]) + "\"/>\n";
      }
    }
    o += "</g>\n";
  }

  // Grid lines and ticks.
  const double xs = niceStep(x1 - x0, 6), ys = niceStep(y1 - y0, 6);
  o += "<g stroke=\"#ddd\" stroke-width=\"1\">\n";
  std::string labels;
  for (double t = std::ceil(x0 / xs - 1e-9) * xs; t <= x1 + xs * 1e-9; t += xs) {
    o += "<line x1=\"" + svgNum(sx(t)) + "\" y1=\"" + svgNum(kTop) + "\" x2=\"" + svgNum(sx(t)) +
         "\" y2=\"" + svgNum(kTop + ph) + "\"/>\n";
    labels += "<text class=\"tick\" x=\"" + svgNum(sx(t)) + "\" y=\"" + svgNum(kTop + ph + 16) +
              "\" text-anchor=\"middle\">" + tickLabel(t, xs) + "</text>\n";
  }
  for (double t = std::ceil(y0 / ys - 1e-9) * ys; t <= y1 + ys * 1e-9; t += ys) {
    o += "<line x1=\"" + svgNum(kLeft) + "\" y1=\"" + svgNum(sy(t)) + "\" x2=\"" +
         svgNum(kLeft + pw) + "\" y2=\"" + svgNum(sy(t)) + "\"/>\n";
    labels += "<text class=\"tick\" x=\"" + svgNum(kLeft - 6) + "\" y=\"" + svgNum(sy(t) + 4) +
              "\" text-anchor=\"end\">" + tickLabel(t, ys) + "</text>\n";
  }
  o += "</g>\n" + labels;

  // Data, clipped to the axes.
  o += "<g clip-path=\"url(#plot)\">\n";
  for (std::size_t k = 0; k < series_.size(); ++k) {
    const Series& s = series_[k];
    for (const auto& b : s.bars) {
      const double left = sx(b.x0), right = sx(b.x1), top = sy(std::max(b.height, 0.0)),
                   bottom = sy(0);
      o += "<rect class=\"bar\" x=\"" + svgNum(left) + "\" y=\"" + svgNum(top) + "\" width=\"" +
           svgNum(std::max(0.0, right - left)) + "\" height=\"" +
           svgNum(std::max(0.0, bottom - top)) + "\" fill=\"" + xmlEscape(s.colour) + "\"/>\n";
    }
    for (const auto& [px, py] : s.points) {
      o += "<circle class=\"point\" cx=\"" + svgNum(sx(px)) + "\" cy=\"" + svgNum(sy(py)) +
           "\" r=\"3.5\" fill=\"" + xmlEscape(s.colour) +
           "\" stroke=\"black\" stroke-width=\"0.5\"/>\n";
    }
  }
  o += "</g>\n";

  // Frame, axis labels, legend, note.
  o += "<rect x=\"" + svgNum(kLeft) + "\" y=\"" + svgNum(kTop) + "\" width=\"" + svgNum(pw) +
       "\" height=\"" + svgNum(ph) + "\" fill=\"none\" stroke=\"black\"/>\n";
  o += "<text x=\"" + svgNum(kLeft + pw / 2) + "\" y=\"" + svgNum(kTop + ph + 38) +
       "\" text-anchor=\"middle\">" + xmlEscape(x_label_) + "</text>\n";
  o += "<text x=\"18\" y=\"" + svgNum(kTop + ph / 2) +
       "\" text-anchor=\"middle\" transform=\"rotate(-90 18 " + svgNum(kTop + ph / 2) + ")\">" +
       xmlEscape(y_label_) + "</text>\n";
  double ly = kTop + 10;
  for (const auto& s : series_) {
    const double lx = kLeft + pw + 14;
    o += "<g class=\"legend\"><rect x=\"" + svgNum(lx) + "\" y=\"" + svgNum(ly - 9) +
         "\" width=\"12\" height=\"12\" fill=\"" + xmlEscape(s.colour) +
         "\" stroke=\"black\" stroke-width=\"0.5\"/><text x=\"" + svgNum(lx + 18) + "\" y=\"" +
         svgNum(ly + 1) + "\">" + xmlEscape(s.label) + "</text></g>\n";
    ly += 20;
  }
  if (!note_.empty()) {
    o += "<text x=\"" + svgNum(kLeft) + "\" y=\"" + svgNum(height_ - 6) +
         "\" font-size=\"10\" fill=\"#555\">" + xmlEscape(note_) + "</text>\n";
  }
  o += "</svg>\n";
  return o;
}

}  // namespace ta::tools
