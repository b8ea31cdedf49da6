// `gazeprompt render`: draw one gaze crosshair on a PNG.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "cli/command.h"
#include "core/crosshair.h"
#include "core/error.h"
#include "io/png.h"

namespace {

struct RenderOptions {
  std::string image;
  std::string gaze;
  std::string out;
  double opacity = gp::CrosshairStyle{}.opacity;
};

gp::Vec2 parse_gaze(const std::string& text) {
  const auto comma = text.find(',');
  if (comma == std::string::npos) throw gp::UserError("--gaze: expected X,Y in pixels, got '" + text + "'");
  try {
    std::size_t nx = 0, ny = 0;
    const std::string xs = text.substr(0, comma), ys = text.substr(comma + 1);
    const double x = std::stod(xs, &nx), y = std::stod(ys, &ny);
    if (nx != xs.size() || ny != ys.size()) throw std::invalid_argument("trailing characters");
    return {x, y};
  } catch (const std::exception&) {
    throw gp::UserError("--gaze: expected X,Y in pixels, got '" + text + "'");
  }
}

int run_render(const RenderOptions& o) {
  const gp::Vec2 gaze = parse_gaze(o.gaze);
  gp::CrosshairStyle style;
  if (!(o.opacity >= 0.0 && o.opacity <= 1.0)) {
    throw gp::UserError("--opacity: must be in [0, 1], got " + std::to_string(o.opacity));
  }
  style.opacity = o.opacity;
  gp::ImageRGB8 image = gp::io::read_png(o.image);
  const bool drawn = gp::draw_crosshair(image.view(), gaze, style);
  gp::io::write_png(o.out, image.view());
  if (drawn) {
    std::printf("drew crosshair at (%.2f, %.2f) on %dx%d %s -> %s\n", gaze.x, gaze.y, image.width,
                image.height, o.image.c_str(), o.out.c_str());
  } else {
    std::fprintf(stderr,
                 "gazeprompt render: warning: gaze (%g, %g) is outside the %dx%d image (or not finite); "
                 "wrote it unchanged to %s\n",
                 gaze.x, gaze.y, image.width, image.height, o.out.c_str());
    std::printf("no crosshair drawn: gaze outside the image; %s written unchanged\n", o.out.c_str());
  }
  return 0;
}

const bool registered =
    gp::cli::register_command("render", "Draw one gaze crosshair on a PNG image", [](CLI::App& app) {
      auto opts = std::make_shared<RenderOptions>();
      app.add_option("--image", opts->image, "input PNG (RGB, RGBA, grey or palette)")->required();
      app.add_option("--gaze", opts->gaze,
                     "gaze point X,Y in the input's pixel coordinates ((0,0) = top-left corner)")
          ->required();
      app.add_option("--out", opts->out, "output PNG (written atomically)")->required();
      app.add_option("--opacity", opts->opacity, "crosshair opacity in [0, 1] (default 0.85)");
      return [opts] { return run_render(*opts); };
    });

}  // namespace
