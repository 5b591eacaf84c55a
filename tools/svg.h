// Minimal SVG plotting for reports and previews: axes with ticks, lines,
// points, a heat map with a colour bar, bars and a legend, all as one
// self-contained <svg> element (no scripts, no external resources). Drawing
// lives here in tools/, never in the maths types.
#ifndef AUVSLAM_TOOLS_SVG_H_
#define AUVSLAM_TOOLS_SVG_H_

#include <Eigen/Core>
#include <string>
#include <vector>

namespace auvslam {

class SvgPlot {
 public:
  // Pixel size of the whole figure.
  SvgPlot(int width_px, int height_px, std::string title);

  // Data ranges; `equal_aspect` keeps metres square (maps, trajectories).
  void SetRange(double x0, double x1, double y0, double y1,
                bool equal_aspect = false);
  void SetLabels(std::string x_label, std::string y_label);
  // y axis pointing up (default) or down (image rows).
  void AddLine(const std::vector<Eigen::Vector2d>& pts,
               const std::string& colour, double width_px,
               const std::string& legend = "", bool dashed = false);
  void AddPoints(const std::vector<Eigen::Vector2d>& pts,
                 const std::string& colour, double radius_px,
                 const std::string& legend = "");
  // values[j * nx + i] at cell centres covering [x0, x1] x [y0, y1]; NaN is
  // transparent. Colour map viridis between vmin and vmax, with a colour bar.
  void AddHeatmap(const std::vector<double>& values, int nx, int ny, double x0,
                  double x1, double y0, double y1, double vmin, double vmax,
                  const std::string& unit);
  // Vertical bars at x positions (category index), with labels.
  void AddBars(const std::vector<double>& values,
               const std::vector<std::string>& labels,
               const std::string& colour,
               const std::vector<double>& errors = {});
  // Category labels under x = 0, 1, ... instead of numeric ticks.
  void SetCategories(std::vector<std::string> labels) {
    category_labels_ = std::move(labels);
  }
  std::string ToString() const;

  // A colour of a fixed palette (series k).
  static std::string Palette(int k);

 private:
  double X(double x) const;
  double Y(double y) const;
  std::string body_;
  std::vector<std::pair<std::string, std::string>> legend_;  // colour, label
  std::string title_, xlabel_, ylabel_;
  int w_, h_;
  double left_ = 64, right_ = 24, top_ = 32, bottom_ = 44;
  double x0_ = 0, x1_ = 1, y0_ = 0, y1_ = 1;
  bool range_set_ = false;
  std::string colourbar_;
  std::vector<std::string> category_labels_;
};

std::string Viridis(double f);  // f in [0, 1] -> "#rrggbb"
// `s` with < > & " escaped, for SVG and HTML text and attribute values.
std::string Escape(const std::string& s);

}  // namespace auvslam

#endif  // AUVSLAM_TOOLS_SVG_H_
