#include "tools/svg.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace auvslam {
namespace {

std::string Num(double v) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.1f", v);
  return b;
}

// "Nice" tick spacing for a range.
double TickStep(double span, int target) {
  const double raw = span / std::max(target, 1);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  return (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * mag;
}

std::string TickLabel(double v) {
  char b[32];
  // Ticks are multiples of the step: a rounding residue (1e-17, -0) is 0.
  if (std::abs(v) < 1e-12) v = 0;
  double r = std::round(v * 1000) / 1000;
  if (r == 0) r = 0;  // no "-0"
  if (std::abs(v) >= 1e4 || (std::abs(v) < 1e-2 && v != 0))
    std::snprintf(b, sizeof(b), "%.2g", v);
  else
    std::snprintf(b, sizeof(b), "%g", r);
  return b;
}

}  // namespace

std::string Escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else if (c == '"')
      o += "&quot;";
    else
      o += c;
  }
  return o;
}

std::string Viridis(double f) {
  // Viridis, 9 anchor colours, linear in between.
  static const double c[9][3] = {
      {68, 1, 84},    {71, 44, 122},  {59, 81, 139},
      {44, 113, 142}, {33, 144, 141}, {39, 173, 129},
      {92, 200, 99},  {170, 220, 50}, {253, 231, 37}};
  f = std::clamp(std::isfinite(f) ? f : 0.0, 0.0, 1.0) * 8;
  const int k = std::min(static_cast<int>(f), 7);
  const double u = f - k;
  char b[8];
  std::snprintf(b, sizeof(b), "#%02x%02x%02x",
                static_cast<int>(c[k][0] + u * (c[k + 1][0] - c[k][0])),
                static_cast<int>(c[k][1] + u * (c[k + 1][1] - c[k][1])),
                static_cast<int>(c[k][2] + u * (c[k + 1][2] - c[k][2])));
  return b;
}

std::string SvgPlot::Palette(int k) {
  static const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                   "#9467bd", "#8c564b", "#e377c2", "#17becf",
                                   "#bcbd22", "#7f7f7f"};
  return kColours[((k % 10) + 10) % 10];
}

SvgPlot::SvgPlot(int w, int h, std::string title)
    : title_(std::move(title)), w_(w), h_(h) {}

void SvgPlot::SetRange(double x0, double x1, double y0, double y1,
                       bool equal_aspect) {
  if (!(x1 > x0)) x1 = x0 + 1;
  if (!(y1 > y0)) y1 = y0 + 1;
  if (equal_aspect) {
    const double pw = w_ - left_ - right_ - (colourbar_.empty() ? 0 : 0),
                 ph = h_ - top_ - bottom_;
    const double sx = (x1 - x0) / pw, sy = (y1 - y0) / ph, s = std::max(sx, sy);
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    x0 = cx - 0.5 * s * pw;
    x1 = cx + 0.5 * s * pw;
    y0 = cy - 0.5 * s * ph;
    y1 = cy + 0.5 * s * ph;
  }
  x0_ = x0;
  x1_ = x1;
  y0_ = y0;
  y1_ = y1;
  range_set_ = true;
}

void SvgPlot::SetLabels(std::string x, std::string y) {
  xlabel_ = std::move(x);
  ylabel_ = std::move(y);
}

double SvgPlot::X(double x) const {
  return left_ + (x - x0_) / (x1_ - x0_) * (w_ - left_ - right_);
}
double SvgPlot::Y(double y) const {
  return h_ - bottom_ - (y - y0_) / (y1_ - y0_) * (h_ - top_ - bottom_);
}

void SvgPlot::AddLine(const std::vector<Eigen::Vector2d>& pts,
                      const std::string& colour, double width,
                      const std::string& legend, bool dashed) {
  if (pts.empty()) return;
  std::string d;
  // Thin very long lines to at most ~4000 vertices.
  const size_t step = std::max<size_t>(1, pts.size() / 4000);
  for (size_t i = 0; i < pts.size(); i += step) {
    if (!std::isfinite(pts[i].x()) || !std::isfinite(pts[i].y())) continue;
    d +=
        (d.empty() ? "M" : "L") + Num(X(pts[i].x())) + "," + Num(Y(pts[i].y()));
  }
  body_ += "<path d=\"" + d + "\" fill=\"none\" stroke=\"" + colour +
           "\" stroke-width=\"" + Num(width) + "\"" +
           (dashed ? " stroke-dasharray=\"5,3\"" : "") +
           " stroke-linejoin=\"round\"/>\n";
  if (!legend.empty()) legend_.emplace_back(colour, legend);
}

void SvgPlot::AddPoints(const std::vector<Eigen::Vector2d>& pts,
                        const std::string& colour, double r,
                        const std::string& legend) {
  const size_t step = std::max<size_t>(1, pts.size() / 5000);
  body_ += "<g fill=\"" + colour + "\">";
  for (size_t i = 0; i < pts.size(); i += step)
    body_ += "<circle cx=\"" + Num(X(pts[i].x())) + "\" cy=\"" +
             Num(Y(pts[i].y())) + "\" r=\"" + Num(r) + "\"/>";
  body_ += "</g>\n";
  if (!legend.empty()) legend_.emplace_back(colour, legend);
}

void SvgPlot::AddHeatmap(const std::vector<double>& v, int nx, int ny,
                         double x0, double x1, double y0, double y1,
                         double vmin, double vmax, const std::string& unit) {
  // Downsample to at most ~120 x 120 rectangles.
  const int sx = std::max(1, (nx + 119) / 120),
            sy = std::max(1, (ny + 119) / 120);
  const double cw = (x1 - x0) / nx, ch = (y1 - y0) / ny;
  const double span = vmax > vmin ? vmax - vmin : 1;
  body_ += "<g shape-rendering=\"crispEdges\">";
  for (int j = 0; j < ny; j += sy) {
    for (int i = 0; i < nx; i += sx) {
      double acc = 0;
      int n = 0;
      for (int b = j; b < std::min(ny, j + sy); ++b)
        for (int a = i; a < std::min(nx, i + sx); ++a) {
          const double val = v[static_cast<size_t>(b) * nx + a];
          if (std::isfinite(val)) {
            acc += val;
            ++n;
          }
        }
      if (n == 0) continue;
      const double xa = X(x0 + i * cw), xb = X(x0 + std::min(nx, i + sx) * cw);
      const double ya = Y(y0 + std::min(ny, j + sy) * ch), yb = Y(y0 + j * ch);
      body_ += "<rect x=\"" + Num(xa) + "\" y=\"" + Num(ya) + "\" width=\"" +
               Num(xb - xa + 0.5) + "\" height=\"" + Num(yb - ya + 0.5) +
               "\" fill=\"" + Viridis((acc / n - vmin) / span) + "\"/>";
    }
  }
  body_ += "</g>\n";
  // Colour bar on the right margin.
  right_ = std::max(right_, 70.0);
  colourbar_.clear();
  const double bx = w_ - 56, by0 = top_, by1 = h_ - bottom_;
  for (int k = 0; k < 32; ++k) {
    const double ya = by1 - (k + 1) * (by1 - by0) / 32,
                 hgt = (by1 - by0) / 32 + 0.5;
    colourbar_ += "<rect x=\"" + Num(bx) + "\" y=\"" + Num(ya) +
                  "\" width=\"12\" height=\"" + Num(hgt) + "\" fill=\"" +
                  Viridis((k + 0.5) / 32) + "\"/>";
  }
  colourbar_ += "<text x=\"" + Num(bx + 16) + "\" y=\"" + Num(by0 + 8) +
                "\" font-size=\"10\">" + TickLabel(vmax) + "</text>";
  colourbar_ += "<text x=\"" + Num(bx + 16) + "\" y=\"" + Num(by1) +
                "\" font-size=\"10\">" + TickLabel(vmin) + "</text>";
  colourbar_ += "<text x=\"" + Num(w_ - 4.0) + "\" y=\"" + Num(by0 - 6) +
                "\" font-size=\"10\" text-anchor=\"end\">" + Escape(unit) +
                "</text>";
}

void SvgPlot::AddBars(const std::vector<double>& values,
                      const std::vector<std::string>& labels,
                      const std::string& colour,
                      const std::vector<double>& errors) {
  const int n = static_cast<int>(values.size());
  if (!range_set_) {
    double vmax = 0;
    for (int i = 0; i < n; ++i)
      vmax =
          std::max(vmax, values[i] + (i < (int)errors.size() ? errors[i] : 0));
    SetRange(-0.5, n - 0.5, 0, vmax > 0 ? vmax * 1.1 : 1);
  }
  for (int i = 0; i < n; ++i) {
    const double xa = X(i - 0.35), xb = X(i + 0.35), ya = Y(values[i]),
                 yb = Y(0);
    body_ += "<rect x=\"" + Num(xa) + "\" y=\"" + Num(ya) + "\" width=\"" +
             Num(xb - xa) + "\" height=\"" + Num(std::max(0.0, yb - ya)) +
             "\" fill=\"" + colour + "\"><title>" + Escape(labels[i]) + ": " +
             TickLabel(values[i]) + "</title></rect>";
    if (i < static_cast<int>(errors.size()) && errors[i] > 0) {
      const double xm = X(i), e0 = Y(values[i] - errors[i]),
                   e1 = Y(values[i] + errors[i]);
      body_ += "<path d=\"M" + Num(xm) + "," + Num(e0) + "V" + Num(e1) + "M" +
               Num(xm - 4) + "," + Num(e1) + "H" + Num(xm + 4) + "M" +
               Num(xm - 4) + "," + Num(e0) + "H" + Num(xm + 4) +
               "\" stroke=\"#333\" fill=\"none\"/>";
    }
  }
  category_labels_ = labels;
}

std::string SvgPlot::ToString() const {
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" +
                  std::to_string(w_) + "\" height=\"" + std::to_string(h_) +
                  "\" viewBox=\"0 0 " + std::to_string(w_) + " " +
                  std::to_string(h_) +
                  "\" font-family=\"sans-serif\" class=\"plot\">\n";
  s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s += "<text x=\"" + Num(w_ / 2.0) +
       "\" y=\"20\" text-anchor=\"middle\" font-size=\"14\">" + Escape(title_) +
       "</text>\n";
  const double px0 = left_, px1 = w_ - right_, py0 = top_, py1 = h_ - bottom_;
  s += "<defs><clipPath id=\"c" +
       std::to_string(reinterpret_cast<uintptr_t>(this) % 100000) +
       "\"><rect x=\"" + Num(px0) + "\" y=\"" + Num(py0) + "\" width=\"" +
       Num(px1 - px0) + "\" height=\"" + Num(py1 - py0) +
       "\"/></clipPath></defs>\n";
  s += "<g clip-path=\"url(#c" +
       std::to_string(reinterpret_cast<uintptr_t>(this) % 100000) + ")\">\n" +
       body_ + "</g>\n";
  s += "<rect x=\"" + Num(px0) + "\" y=\"" + Num(py0) + "\" width=\"" +
       Num(px1 - px0) + "\" height=\"" + Num(py1 - py0) +
       "\" fill=\"none\" stroke=\"#333\"/>\n";
  // Ticks.
  if (category_labels_.empty()) {
    const double dx = TickStep(x1_ - x0_, 6);
    for (double v = std::ceil(x0_ / dx) * dx; v <= x1_ + 1e-9 * dx; v += dx) {
      s += "<path d=\"M" + Num(X(v)) + "," + Num(py1) +
           "v5\" stroke=\"#333\"/><text x=\"" + Num(X(v)) + "\" y=\"" +
           Num(py1 + 16) + "\" text-anchor=\"middle\" font-size=\"10\">" +
           TickLabel(v) + "</text>\n";
    }
  } else {
    for (size_t i = 0; i < category_labels_.size(); ++i)
      s += "<text x=\"" + Num(X(static_cast<double>(i))) + "\" y=\"" +
           Num(py1 + 14) + "\" text-anchor=\"middle\" font-size=\"10\">" +
           Escape(category_labels_[i]) + "</text>\n";
  }
  const double dy = TickStep(y1_ - y0_, 5);
  for (double v = std::ceil(y0_ / dy) * dy; v <= y1_ + 1e-9 * dy; v += dy) {
    s += "<path d=\"M" + Num(px0) + "," + Num(Y(v)) +
         "h-5\" stroke=\"#333\"/><text x=\"" + Num(px0 - 7) + "\" y=\"" +
         Num(Y(v) + 3) + "\" text-anchor=\"end\" font-size=\"10\">" +
         TickLabel(v) + "</text>\n";
  }
  if (!xlabel_.empty())
    s += "<text x=\"" + Num((px0 + px1) / 2) + "\" y=\"" + Num(h_ - 8.0) +
         "\" text-anchor=\"middle\" font-size=\"11\">" + Escape(xlabel_) +
         "</text>\n";
  if (!ylabel_.empty())
    s += "<text transform=\"translate(14," + Num((py0 + py1) / 2) +
         ") rotate(-90)\" text-anchor=\"middle\" "
         "font-size=\"11\">" +
         Escape(ylabel_) + "</text>\n";
  s += colourbar_;
  // Legend.
  double ly = py0 + 14;
  for (const auto& [colour, label] : legend_) {
    s += "<rect x=\"" + Num(px0 + 8) + "\" y=\"" + Num(ly - 8) +
         "\" width=\"12\" height=\"4\" fill=\"" + colour + "\"/><text x=\"" +
         Num(px0 + 24) + "\" y=\"" + Num(ly - 3) + "\" font-size=\"11\">" +
         Escape(label) + "</text>\n";
    ly += 15;
  }
  s += "</svg>\n";
  return s;
}

}  // namespace auvslam
