#pragma once
// Small inline-SVG chart builders for the HTML report: no scripts, no external resources.
// Every chart is one <svg id="..."> element with a title, labelled axes and a legend, drawn in
// the Okabe-Ito colour-blind-safe palette. Non-finite values are skipped.

#include <cmath>
#include <string>
#include <vector>

namespace gp::analysis::svg {

// Okabe-Ito palette (blue, orange, bluish green, reddish purple, sky blue, vermillion, yellow).
const std::vector<std::string>& palette();

std::string escape(const std::string& text);  // XML/HTML text escaping

struct Series {
  std::string name;
  std::vector<double> x;
  std::vector<double> y;
};

struct LineChartOptions {
  std::string title, x_label, y_label;
  bool markers = true;
  bool log_y = false;
  int width = 560, height = 320;
  double y_min = std::nan("");  // fixed y range when both are set (linear axes)
  double y_max = std::nan("");
};
std::string line_chart(const std::string& id, const std::vector<Series>& series, const LineChartOptions& o);

struct BarSeries {
  std::string name;
  std::vector<double> values;    // one per category
  std::vector<double> err_low;   // optional, absolute lower ends of error bars
  std::vector<double> err_high;  // optional, absolute upper ends
};
struct BarChartOptions {
  std::string title, y_label;
  double y_max = 0.0;  // 0: automatic
  int width = 640, height = 320;
};
std::string bar_chart(const std::string& id, const std::vector<std::string>& categories,
                      const std::vector<BarSeries>& series, const BarChartOptions& o);

struct HistogramOptions {
  std::string title, x_label;
  int bins = 20;
  int width = 420, height = 260;
};
// Overlaid (semi-transparent) histograms of several samples on a common bin grid.
std::string histogram(const std::string& id, const std::vector<Series>& samples_in_y,
                      const HistogramOptions& o);

// "Nice" tick values covering [lo, hi] (about `count` of them).
std::vector<double> nice_ticks(double lo, double hi, int count = 5);

}  // namespace gp::analysis::svg
