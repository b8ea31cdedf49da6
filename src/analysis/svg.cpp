#include "analysis/svg.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace gp::analysis::svg {
namespace {

constexpr int kLeft = 64, kRight = 16, kTop = 48, kBottom = 52;

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

std::string tick_label(double v) {
  char buf[32];
  const double a = std::abs(v);
  if (a != 0.0 && (a >= 1e5 || a < 1e-3)) {
    std::snprintf(buf, sizeof buf, "%.0e", v);
  } else {
    std::snprintf(buf, sizeof buf, "%g", v);
  }
  return buf;
}

struct Frame {
  int width, height;
  double x0, x1, y0, y1;
  bool log_y = false;
  double px(double x) const { return kLeft + (x - x0) / (x1 - x0) * (width - kLeft - kRight); }
  double py(double y) const {
    const double v = log_y ? std::log10(y) : y;
    return height - kBottom - (v - y0) / (y1 - y0) * (height - kTop - kBottom);
  }
};

std::string open_svg(const std::string& id, int w, int h, const std::string& title) {
  std::ostringstream s;
  s << "<svg id=\"" << escape(id) << "\" class=\"chart\" xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 "
    << w << " " << h << "\" width=\"" << w << "\" height=\"" << h << "\" role=\"img\" aria-label=\""
    << escape(title) << "\">"
    << "<title>" << escape(title) << "</title>"
    << "<text class=\"ctitle\" x=\"" << kLeft << "\" y=\"20\">" << escape(title) << "</text>";
  return s.str();
}

void axes(std::ostringstream& s, const Frame& f, const std::vector<double>& yticks,
          const std::string& x_label, const std::string& y_label) {
  for (double t : yticks) {
    const double y = f.log_y ? f.py(t) : f.py(t);
    s << "<line class=\"grid\" x1=\"" << kLeft << "\" x2=\"" << f.width - kRight << "\" y1=\"" << num(y)
      << "\" y2=\"" << num(y) << "\"/>";
    s << "<text class=\"tick\" x=\"" << kLeft - 6 << "\" y=\"" << num(y + 4) << "\" text-anchor=\"end\">"
      << tick_label(t) << "</text>";
  }
  s << "<line class=\"axis\" x1=\"" << kLeft << "\" x2=\"" << f.width - kRight << "\" y1=\""
    << f.height - kBottom << "\" y2=\"" << f.height - kBottom << "\"/>";
  s << "<line class=\"axis\" x1=\"" << kLeft << "\" x2=\"" << kLeft << "\" y1=\"" << kTop << "\" y2=\""
    << f.height - kBottom << "\"/>";
  s << "<text class=\"label\" x=\"" << (kLeft + f.width - kRight) / 2 << "\" y=\"" << f.height - 10
    << "\" text-anchor=\"middle\">" << escape(x_label) << "</text>";
  s << "<text class=\"label\" transform=\"translate(14," << (kTop + f.height - kBottom) / 2
    << ") rotate(-90)\" text-anchor=\"middle\">" << escape(y_label) << "</text>";
}

// One row under the title, left-aligned with the plot area.
void legend(std::ostringstream& s, int width, const std::vector<std::string>& names) {
  double x = kLeft;
  s << "<g class=\"legend-row\">";
  for (std::size_t i = 0; i < names.size(); ++i) {
    const double w = 18 + 6.4 * static_cast<double>(names[i].size());
    if (x + w > width - kRight && x > kLeft) break;
    s << "<rect x=\"" << num(x) << "\" y=\"27\" width=\"12\" height=\"10\" rx=\"2\" fill=\""
      << palette()[i % palette().size()] << "\"/>";
    s << "<text class=\"legend\" x=\"" << num(x + 16) << "\" y=\"36\">" << escape(names[i]) << "</text>";
    x += w + 12;
  }
  s << "</g>";
}

}  // namespace

const std::vector<std::string>& palette() {
  static const std::vector<std::string> p = {"#0072B2", "#E69F00", "#009E73", "#CC79A7",
                                             "#56B4E9", "#D55E00", "#F0E442"};
  return p;
}

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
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
      default:
        out += c;
    }
  }
  return out;
}

std::vector<double> nice_ticks(double lo, double hi, int count) {
  if (!(hi > lo)) hi = lo + 1.0;
  const double raw = (hi - lo) / std::max(1, count);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  }
  std::vector<double> t;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step)
    t.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  return t;
}

std::string line_chart(const std::string& id, const std::vector<Series>& series, const LineChartOptions& o) {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& s : series) {
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (o.log_y && s.y[i] <= 0)) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      const double y = o.log_y ? std::log10(s.y[i]) : s.y[i];
      y0 = std::min(y0, y);
      y1 = std::max(y1, y);
    }
  }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (x1 == x0) x1 = x0 + 1;
  std::vector<double> yticks;
  if (o.log_y) {
    y0 = std::floor(y0 * 4) / 4;
    y1 = std::ceil(y1 * 4) / 4;
    if (y1 == y0) y1 = y0 + 1;
    for (double e = std::floor(y0); e <= std::ceil(y1); e += 1.0) {
      for (double m : {1.0, 2.0, 5.0}) {
        const double v = m * std::pow(10.0, e);
        if (std::log10(v) >= y0 - 1e-9 && std::log10(v) <= y1 + 1e-9) yticks.push_back(v);
      }
    }
  } else if (std::isfinite(o.y_min) && std::isfinite(o.y_max) && o.y_max > o.y_min) {
    y0 = o.y_min;
    y1 = o.y_max;
    yticks = nice_ticks(y0, y1);
  } else {
    const double pad = 0.06 * (y1 - y0 == 0 ? 1 : y1 - y0);
    y0 = y0 >= 0 && y0 - pad < 0 ? 0 : y0 - pad;
    y1 += pad;
    yticks = nice_ticks(y0, y1);
    y0 = std::min(y0, yticks.front());
    y1 = std::max(y1, yticks.back());
  }
  Frame f{o.width, o.height, x0, x1, y0, y1, o.log_y};
  std::ostringstream s;
  s << open_svg(id, o.width, o.height, o.title);
  axes(s, f, yticks, o.x_label, o.y_label);
  for (double t : nice_ticks(x0, x1, 6)) {
    if (t < x0 - 1e-9 || t > x1 + 1e-9) continue;
    s << "<text class=\"tick\" x=\"" << num(f.px(t)) << "\" y=\"" << o.height - kBottom + 16
      << "\" text-anchor=\"middle\">" << tick_label(t) << "</text>";
  }
  std::vector<std::string> names;
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& sr = series[k];
    names.push_back(sr.name);
    const std::string& c = palette()[k % palette().size()];
    std::ostringstream pts;
    std::size_t count = 0;
    for (std::size_t i = 0; i < sr.x.size() && i < sr.y.size(); ++i) {
      if (!std::isfinite(sr.x[i]) || !std::isfinite(sr.y[i]) || (o.log_y && sr.y[i] <= 0)) continue;
      pts << num(f.px(sr.x[i])) << "," << num(f.py(sr.y[i])) << " ";
      ++count;
    }
    s << "<polyline class=\"series\" fill=\"none\" stroke=\"" << c << "\" stroke-width=\"2\" points=\""
      << pts.str() << "\"/>";
    if (o.markers && count <= 60) {
      for (std::size_t i = 0; i < sr.x.size() && i < sr.y.size(); ++i) {
        if (!std::isfinite(sr.x[i]) || !std::isfinite(sr.y[i]) || (o.log_y && sr.y[i] <= 0)) continue;
        s << "<circle cx=\"" << num(f.px(sr.x[i])) << "\" cy=\"" << num(f.py(sr.y[i])) << "\" r=\"3\" fill=\""
          << c << "\"/>";
      }
    }
  }
  legend(s, o.width, names);
  s << "</svg>";
  return s.str();
}

std::string bar_chart(const std::string& id, const std::vector<std::string>& categories,
                      const std::vector<BarSeries>& series, const BarChartOptions& o) {
  double ymax = o.y_max;
  if (ymax <= 0) {
    for (const auto& s : series) {
      for (double v : s.values) {
        if (std::isfinite(v)) ymax = std::max(ymax, v);
      }
      for (double v : s.err_high) {
        if (std::isfinite(v)) ymax = std::max(ymax, v);
      }
    }
    ymax = ymax > 0 ? ymax * 1.08 : 1.0;
  }
  const auto yticks = nice_ticks(0, ymax);
  ymax = std::max(ymax, yticks.back());
  Frame f{o.width, o.height, 0.0, static_cast<double>(std::max<std::size_t>(1, categories.size())),
          0.0,     ymax};
  std::ostringstream s;
  s << open_svg(id, o.width, o.height, o.title);
  axes(s, f, yticks, "", o.y_label);
  const double group_w = f.px(1) - f.px(0);
  const double bar_w = group_w * 0.8 / std::max<std::size_t>(1, series.size());
  std::vector<std::string> names;
  for (std::size_t k = 0; k < series.size(); ++k) names.push_back(series[k].name);
  for (std::size_t c = 0; c < categories.size(); ++c) {
    s << "<text class=\"tick\" x=\"" << num(f.px(c + 0.5)) << "\" y=\"" << o.height - kBottom + 16
      << "\" text-anchor=\"middle\">" << escape(categories[c]) << "</text>";
    for (std::size_t k = 0; k < series.size(); ++k) {
      const auto& sr = series[k];
      if (c >= sr.values.size() || !std::isfinite(sr.values[c])) continue;
      const double x = f.px(static_cast<double>(c)) + group_w * 0.1 + bar_w * k;
      const double y = f.py(sr.values[c]);
      s << "<rect class=\"bar\" x=\"" << num(x) << "\" y=\"" << num(y) << "\" width=\"" << num(bar_w - 1.5)
        << "\" height=\"" << num(f.py(0) - y) << "\" fill=\"" << palette()[k % palette().size()]
        << "\"><title>"
        << escape(sr.name + " / " + categories[c] + ": " + tick_label(std::round(sr.values[c] * 10) / 10))
        << "</title></rect>";
      if (c < sr.err_low.size() && c < sr.err_high.size() && std::isfinite(sr.err_low[c]) &&
          std::isfinite(sr.err_high[c])) {
        const double cx = x + (bar_w - 1.5) / 2;
        s << "<path class=\"err\" d=\"M" << num(cx) << "," << num(f.py(sr.err_low[c])) << "V"
          << num(f.py(sr.err_high[c])) << "M" << num(cx - 3) << "," << num(f.py(sr.err_low[c])) << "h6M"
          << num(cx - 3) << "," << num(f.py(sr.err_high[c])) << "h6\"/>";
      }
    }
  }
  legend(s, o.width, names);
  s << "</svg>";
  return s.str();
}

std::string histogram(const std::string& id, const std::vector<Series>& samples, const HistogramOptions& o) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& sm : samples) {
    for (double v : sm.y) {
      if (!std::isfinite(v)) continue;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  if (!std::isfinite(lo)) lo = 0, hi = 1;
  if (hi == lo) hi = lo + 1;
  const auto xt = nice_ticks(lo, hi, 6);
  lo = std::min(lo, xt.front());
  hi = std::max(hi, xt.back());
  const int bins = std::max(1, o.bins);
  std::vector<std::vector<int>> counts(samples.size(), std::vector<int>(bins, 0));
  int cmax = 1;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    for (double v : samples[k].y) {
      if (!std::isfinite(v)) continue;
      const int b = std::clamp(static_cast<int>((v - lo) / (hi - lo) * bins), 0, bins - 1);
      cmax = std::max(cmax, ++counts[k][b]);
    }
  }
  const auto yticks = nice_ticks(0, cmax, 4);
  Frame f{o.width, o.height, lo, hi, 0.0, std::max<double>(cmax, yticks.back())};
  std::ostringstream s;
  s << open_svg(id, o.width, o.height, o.title);
  axes(s, f, yticks, o.x_label, "count");
  for (double t : xt) {
    s << "<text class=\"tick\" x=\"" << num(f.px(t)) << "\" y=\"" << o.height - kBottom + 16
      << "\" text-anchor=\"middle\">" << tick_label(t) << "</text>";
  }
  std::vector<std::string> names;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    names.push_back(samples[k].name);
    for (int b = 0; b < bins; ++b) {
      if (counts[k][b] == 0) continue;
      const double x = f.px(lo + (hi - lo) * b / bins);
      const double w = f.px(lo + (hi - lo) * (b + 1) / bins) - x;
      const double y = f.py(counts[k][b]);
      s << "<rect class=\"hbar\" x=\"" << num(x) << "\" y=\"" << num(y) << "\" width=\""
        << num(std::max(0.5, w - 1)) << "\" height=\"" << num(f.py(0) - y) << "\" fill=\""
        << palette()[k % palette().size()] << "\" fill-opacity=\"0.7\"/>";
    }
  }
  legend(s, o.width, names);
  s << "</svg>";
  return s.str();
}

}  // namespace gp::analysis::svg
