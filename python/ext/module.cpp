// gazeprompt._core: the module, its exceptions, the helpers of common.h, and the torch-free
// bindings (crosshair, heatmaps, position cue sources, CueStream, statistics, rollout tables).
// Every function calls the C++ the CLI calls; nothing is reimplemented here.
#include <nanobind/stl/array.h>
#include <nanobind/stl/filesystem.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <span>

#include "analysis/rollouts.h"
#include "common.h"
#include "core/crosshair.h"
#include "core/cue_stream.h"
#include "core/error.h"
#include "core/heatmap.h"
#include "core/stats.h"
#include "core/version.h"

namespace gp::python {

ImageView image_view(const WritableU8& a, const char* what) {
  check_hwc(a, what);
  if (a.stride(2) != 1 || a.stride(1) != 3 || a.stride(0) < 3 * static_cast<std::int64_t>(a.shape(1))) {
    throw nb::value_error((std::string(what) +
                           ": drawn in place, so its pixels must be packed RGB (strides (>= 3*W, 3, 1) in "
                           "bytes), got strides (" +
                           std::to_string(a.stride(0)) + ", " + std::to_string(a.stride(1)) + ", " +
                           std::to_string(a.stride(2)) + "); pass numpy.ascontiguousarray(image)")
                              .c_str());
  }
  return {a.data(), static_cast<int>(a.shape(1)), static_cast<int>(a.shape(0)), a.stride(0)};
}

void frame_in(const ReadableU8& a, const char* what, FrameIn& out) {
  check_hwc(a, what);
  const int w = static_cast<int>(a.shape(1)), h = static_cast<int>(a.shape(0));
  if (a.stride(2) == 1 && a.stride(1) == 3 && a.stride(0) >= 3 * static_cast<std::int64_t>(w)) {
    out.view = ConstImageView(a.data(), w, h, a.stride(0));
    return;
  }
  out.copy = ImageRGB8(w, h);
  const std::uint8_t* base = a.data();
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int c = 0; c < 3; ++c) {
        out.copy.data[(static_cast<std::size_t>(y) * w + x) * 3 + c] =
            base[y * a.stride(0) + x * a.stride(1) + c * a.stride(2)];
      }
    }
  }
  out.view = out.copy.view();
}

Vec2 point_from(nb::handle xy, const char* what) {
  if (nb::isinstance<nb::tuple>(xy)) {  // the common case, without the sequence protocol
    nb::tuple t = nb::borrow<nb::tuple>(xy);
    if (t.size() == 2) {
      double v[2];
      if (nb::try_cast(t[0], v[0]) && nb::try_cast(t[1], v[1])) return {v[0], v[1]};
    }
  } else if (nb::hasattr(xy, "__len__") && nb::len(xy) == 2) {
    double v[2];
    if (nb::try_cast(xy[0], v[0]) && nb::try_cast(xy[1], v[1])) return {v[0], v[1]};
  }
  throw nb::type_error(
      (std::string(what) + ": expected (x, y), two numbers in pixels, got " + nb::repr(xy).c_str()).c_str());
}

nb::tuple point_tuple(Vec2 p) { return nb::make_tuple(p.x, p.y); }

nb::object point_or_none(const std::optional<Vec2>& p) {
  if (!p) return nb::none();
  return point_tuple(*p);
}

nb::object float_or_none(const std::optional<double>& v) {
  if (!v) return nb::none();
  return nb::float_(*v);
}

nb::ndarray<nb::numpy, std::uint8_t> image_to_numpy(ImageRGB8&& image) {
  auto* heap = new ImageRGB8(std::move(image));
  nb::capsule owner(heap, [](void* p) noexcept { delete static_cast<ImageRGB8*>(p); });
  return nb::ndarray<nb::numpy, std::uint8_t>(
      heap->data.data(), {static_cast<std::size_t>(heap->height), static_cast<std::size_t>(heap->width), 3},
      owner);
}

namespace {

template <class Json>
nb::object json_to_python(const Json& v) {
  switch (v.type()) {
    case nlohmann::json::value_t::null:
      return nb::none();
    case nlohmann::json::value_t::boolean:
      return nb::bool_(v.template get<bool>());
    case nlohmann::json::value_t::number_integer:
      return nb::int_(v.template get<std::int64_t>());
    case nlohmann::json::value_t::number_unsigned:
      return nb::int_(v.template get<std::uint64_t>());
    case nlohmann::json::value_t::number_float:
      return nb::float_(v.template get<double>());
    case nlohmann::json::value_t::string:
      return nb::str(v.template get_ref<const std::string&>().c_str());
    case nlohmann::json::value_t::array: {
      nb::list out;
      for (const auto& item : v) out.append(json_to_python(item));
      return out;
    }
    case nlohmann::json::value_t::object: {
      nb::dict out;
      for (auto it = v.begin(); it != v.end(); ++it)
        out[nb::str(it.key().c_str())] = json_to_python(it.value());
      return out;
    }
    default:
      return nb::none();  // binary and discarded values do not occur in the project's documents
  }
}

const CrosshairStyle& default_style() {
  static const CrosshairStyle style{};
  return style;
}

// str(obj) (nb::str(handle) would borrow a non-str object as if it were one).
std::string py_str(nb::handle h) {
  nb::object s = nb::steal(PyObject_Str(h.ptr()));
  if (!s.is_valid()) throw nb::python_error();
  return nb::borrow<nb::str>(s).c_str();
}

// draw_crosshair's fallback overload: any image the typed one refused gets an error naming it.
[[noreturn]] void refuse_image(nb::handle image) {
  std::string got = nb::str(nb::type_name(image.type())).c_str();
  if (nb::hasattr(image, "dtype") && nb::hasattr(image, "shape")) {
    got += " of dtype " + py_str(image.attr("dtype")) + " and shape " + py_str(image.attr("shape"));
    if (nb::hasattr(image, "flags") && PyObject_IsTrue(image.attr("flags").attr("writeable").ptr()) == 0)
      got += ", read-only";
  }
  throw nb::type_error(
      ("draw_crosshair: image must be a writable uint8 array of shape (H, W, 3) (HWC, RGB), got " + got)
          .c_str());
}

// A cue source built by core's make_position_cue (the same objects export and serve build).
struct PyPositionCue : PyCue {
  using PyCue::PyCue;
};
struct PyKalmanFutureCue : PyPositionCue {
  explicit PyKalmanFutureCue(double horizon_s)
      : PyPositionCue(make_position_cue("kalman-future", CueOptions{.seed = 0, .horizon_s = horizon_s})) {}
};
struct PyCurrentPositionCue : PyPositionCue {
  PyCurrentPositionCue() : PyPositionCue(make_position_cue("current")) {}
};
struct PyRandomCue : PyPositionCue {
  explicit PyRandomCue(unsigned long long seed)
      : PyPositionCue(make_position_cue("random", CueOptions{.seed = seed})) {}
};
struct PyNoCue : PyPositionCue {
  PyNoCue() : PyPositionCue(make_position_cue("none")) {}
};
struct PyRecordedCue : PyCue {
  PyRecordedCue(std::vector<std::optional<std::pair<double, double>>> points, double fps)
      : PyCue(make_recorded_cue(to_points(points), fps)) {}
  static std::vector<std::optional<Vec2>> to_points(
      const std::vector<std::optional<std::pair<double, double>>>& in) {
    std::vector<std::optional<Vec2>> out;
    out.reserve(in.size());
    for (const auto& p : in) out.push_back(p ? std::optional<Vec2>(Vec2{p->first, p->second}) : std::nullopt);
    return out;
  }
};

// Lets a CueStream own a source that Python objects share: forwards to the shared source.
class SharedCue : public CueSource {
 public:
  explicit SharedCue(std::shared_ptr<CueSource> inner) : inner_(std::move(inner)) {}
  Cue next(ConstImageView frame, double t_seconds) override { return inner_->next(frame, t_seconds); }
  void reset() override { inner_->reset(); }
  std::string name() const override { return inner_->name(); }
  void set_instruction(std::string_view instruction) override { inner_->set_instruction(instruction); }

 private:
  std::shared_ptr<CueSource> inner_;
};

struct PyCueStream {
  std::shared_ptr<std::mutex> mutex;  // the source's: a source shared by two streams is still serialised
  CueStream stream;
  PyCueStream(const PyCue& cue, double episode_gap_s, const std::optional<CrosshairStyle>& style)
      : mutex(cue.mutex),
        stream(std::make_unique<SharedCue>(cue.source),
               CueStreamOptions{.style = style.value_or(CrosshairStyle{}), .episode_gap_s = episode_gap_s}) {}
};

nb::tuple cue_result(const Cue& c) {
  return nb::make_tuple(point_or_none(c.point), float_or_none(c.confidence));
}

nb::object rollout_table(const std::vector<analysis::Rollout>& rollouts,
                         const std::optional<std::string>& baseline, bool text) {
  analysis::RolloutTables tables;
  {
    nb::gil_scoped_release release;
    tables = analysis::summarize_rollouts(rollouts, baseline);
  }
  if (text) return nb::str(analysis::format_tables(tables).c_str());
  return to_python(analysis::to_json(tables));
}

void register_core(nb::module_& m) {
  nb::class_<CrosshairStyle>(m, "CrosshairStyle",
                             "The crosshair's geometry (fractions of the image width), colour and opacity "
                             "(core/crosshair.h); the default is the paper's.")
      .def(nb::init<>())
      .def_rw("half_arm", &CrosshairStyle::half_arm)
      .def_rw("arm_thickness", &CrosshairStyle::arm_thickness)
      .def_rw("ring_radius", &CrosshairStyle::ring_radius)
      .def_rw("ring_thickness", &CrosshairStyle::ring_thickness)
      .def_rw("color", &CrosshairStyle::color)
      .def_rw("opacity", &CrosshairStyle::opacity);

  m.def(
      "draw_crosshair",
      [](const WritableU8& image, nb::handle xy, const std::optional<CrosshairStyle>& style) {
        const ImageView view = image_view(image, "draw_crosshair: image");
        const Vec2 p = point_from(xy, "draw_crosshair: xy");
        const CrosshairStyle& s = style ? *style : default_style();
        nb::gil_scoped_release release;
        return draw_crosshair(view, p, s);
      },
      nb::arg("image"), nb::arg("xy"), nb::arg("style").none() = nb::none(),
      "Draws the gaze crosshair centred at xy (pixels of image) into image, in place. Returns False, "
      "leaving the image untouched, when xy is not finite or outside the image.");
  m.def(
      "draw_crosshair",
      [](nb::handle image, nb::handle, nb::handle style) -> bool {
        if (!style.is_none() && !nb::isinstance<CrosshairStyle>(style))
          throw nb::type_error(
              (std::string("draw_crosshair: style must be a gazeprompt.CrosshairStyle or None, got ") +
               nb::str(nb::type_name(style.type())).c_str())
                  .c_str());
        refuse_image(image);
      },
      nb::arg("image"), nb::arg("xy"), nb::arg("style").none() = nb::none());

  m.def(
      "gaussian_target",
      [](std::pair<double, double> center, double sigma, int width, int height) {
        std::vector<float> out;
        {
          nb::gil_scoped_release release;
          out = gaussian_target({center.first, center.second}, sigma, width, height);
        }
        return to_numpy(std::move(out), {static_cast<std::size_t>(height), static_cast<std::size_t>(width)});
      },
      nb::arg("center"), nb::arg("sigma") = kDefaultSigmaCells, nb::arg("width") = kHeatmapSize,
      nb::arg("height") = kHeatmapSize,
      "The predictor's training target: a normalised Gaussian (sum 1) of sigma cells at center (grid "
      "coordinates), float32 array (height, width).");
  m.def(
      "soft_argmax",
      [](const nb::ndarray<const float, nb::ndim<2>, nb::c_contig, nb::device::cpu>& probs) {
        const int h = static_cast<int>(probs.shape(0)), w = static_cast<int>(probs.shape(1));
        const std::span<const float> values(probs.data(), probs.size());
        nb::gil_scoped_release release;
        const Vec2 p = soft_argmax_3x3(values, w, h);
        nb::gil_scoped_acquire acquire;
        return point_tuple(p);
      },
      nb::arg("probs"),
      "The 3x3 soft-argmax of a (H, W) float32 probability map: (x, y) in grid coordinates (cell (c, r) "
      "has centre (c + 0.5, r + 0.5)); (nan, nan) when no value is finite.");
  m.def(
      "heatmap_confidence",
      [](const nb::ndarray<const float, nb::ndim<2>, nb::c_contig, nb::device::cpu>& probs, double sigma) {
        const std::span<const float> v(probs.data(), probs.size());
        return heatmap_confidence(v, sigma, static_cast<int>(probs.shape(1)),
                                  static_cast<int>(probs.shape(0)));
      },
      nb::arg("probs"), nb::arg("sigma") = kDefaultSigmaCells,
      "The predictor's confidence in [0, 1]: the 3x3 peak mass relative to a perfect prediction of a "
      "sigma-cell target.");

  nb::class_<PyCue>(m, "CueSource",
                    "Where (if anywhere) to draw the crosshair on each frame of an episode (core/cue.h). "
                    "Stateful, one episode at a time.")
      .def(
          "next",
          [](PyCue& self, const ReadableU8& frame, double t) {
            FrameIn in;
            frame_in(frame, "frame", in);
            Cue c;
            {
              nb::gil_scoped_release release;
              std::lock_guard lock(*self.mutex);
              c = self.source->next(in.view, t);
            }
            return cue_result(c);
          },
          nb::arg("frame"), nb::arg("t"),
          "The cue for frame (uint8 HWC) seen at t seconds since the episode's start: (xy or None, "
          "confidence or None); xy in frame pixels.")
      .def(
          "reset",
          [](PyCue& self) {
            std::lock_guard lock(*self.mutex);
            self.source->reset();
          },
          "Starts a new episode (filters, caches and EMA cleared).")
      .def(
          "set_instruction",
          [](PyCue& self, const std::string& instruction) {
            nb::gil_scoped_release release;
            std::lock_guard lock(*self.mutex);
            self.source->set_instruction(instruction);
          },
          nb::arg("instruction"), "The task instruction for the following next() calls.")
      .def_prop_ro(
          "name", [](const PyCue& self) { return self.source->name(); },
          "'gaze', 'kalman-future', 'current', 'random', 'none'");
  nb::class_<PyKalmanFutureCue, PyCue>(
      m, "KalmanFutureCue",
      "The colour blob's position extrapolated horizon_s ahead by a constant-"
      "velocity Kalman filter (the paper's Kalman future-position cue).")
      .def(nb::init<double>(), nb::arg("horizon_s") = 0.541);
  nb::class_<PyCurrentPositionCue, PyCue>(
      m, "CurrentPositionCue", "The colour blob's current position (the paper's current-position cue).")
      .def(nb::init<>());
  nb::class_<PyRandomCue, PyCue>(
      m, "RandomCue", "A seeded random point per frame; each reset() after a next() starts a new sequence.")
      .def(nb::init<unsigned long long>(), nb::arg("seed") = 0);
  nb::class_<PyNoCue, PyCue>(m, "NoCue", "Never a point (the vanilla policy).").def(nb::init<>());
  nb::class_<PyRecordedCue, PyCue>(
      m, "RecordedCue",
      "A recorded gaze as a cue: points[k] (None: no crosshair) for the k-th next() "
      "(fps 0), or the sample nearest t (fps > 0).")
      .def(nb::init<std::vector<std::optional<std::pair<double, double>>>, double>(), nb::arg("points"),
           nb::arg("fps") = 0.0);

  nb::class_<PyCueStream>(
      m, "CueStream",
      "The one path from head frames to drawn crosshairs that export and serve use "
      "(core/cue_stream.h): episodes, time since the episode's start, instruction, drawing.")
      .def(nb::init<const PyCue&, double, const std::optional<CrosshairStyle>&>(), nb::arg("source"),
           nb::arg("episode_gap_s") = 5.0, nb::arg("style").none() = nb::none())
      .def(
          "begin_episode",
          [](PyCueStream& self, double t0) {
            std::lock_guard lock(*self.mutex);
            self.stream.begin_episode(t0);
          },
          nb::arg("t0"), "Starts an episode whose clock starts at t0 seconds.")
      .def(
          "observe",
          [](PyCueStream& self, double t, const std::optional<std::string>& instruction) {
            std::lock_guard lock(*self.mutex);
            return self.stream.observe(
                t, instruction ? std::optional<std::string_view>(*instruction) : std::nullopt);
          },
          nb::arg("t"), nb::arg("instruction").none() = nb::none(),
          "The serving rule for a frame arriving at t: a new episode on the first frame, when the "
          "instruction changes, or after a gap longer than episode_gap_s. True when it started one.")
      .def(
          "step",
          [](PyCueStream& self, const WritableU8& frame, double t) {
            const ImageView view = image_view(frame, "frame");
            CueStream::Step st;
            {
              nb::gil_scoped_release release;
              std::lock_guard lock(*self.mutex);
              st = self.stream.step(view, t);
            }
            return nb::make_tuple(point_or_none(st.cue.point), float_or_none(st.cue.confidence), st.drawn);
          },
          nb::arg("frame"), nb::arg("t"),
          "The cue for frame at t, drawn into frame in place: (xy or None, confidence or None, drawn).")
      .def_prop_ro("episode_start", [](const PyCueStream& self) { return self.stream.episode_start(); })
      .def_prop_ro("instruction", [](const PyCueStream& self) { return self.stream.instruction(); });

  // Benchmark helper: the C++ call alone, looped in C++ (bench/python_bench.py compares).
  m.def(
      "_bench_draw_crosshair",
      [](const WritableU8& image, nb::handle xy, int iterations) {
        const ImageView view = image_view(image, "image");
        const Vec2 p = point_from(xy, "xy");
        nb::gil_scoped_release release;
        const auto t0 = std::chrono::steady_clock::now();
        for (int i = 0; i < iterations; ++i) draw_crosshair(view, p);
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / iterations;
      },
      nb::arg("image"), nb::arg("xy"), nb::arg("iterations"));
}

void register_stats(nb::module_& m) {
  nb::module_ s = m.def_submodule("stats", "Rollout statistics (core/stats.h, analysis/rollouts.h)");
  s.def(
      "wilson",
      [](std::int64_t successes, std::int64_t n, double z) {
        const auto i = stats::wilson_interval(successes, n, z);
        return std::make_pair(i.low, i.high);
      },
      nb::arg("successes"), nb::arg("n"), nb::arg("z") = stats::kZ95,
      "Wilson score interval (low, high) of successes/n, proportions in [0, 1].");
  s.def("fisher_exact", &stats::fisher_exact_two_sided, nb::arg("s1"), nb::arg("n1"), nb::arg("s2"),
        nb::arg("n2"), "Two-sided Fisher exact p of s1/n1 against s2/n2.");
  s.def("headroom_gain", &stats::headroom_gain, nb::arg("rate"), nb::arg("baseline").none(),
        "(rate - baseline) / (1 - baseline), proportions.");
  s.def(
      "_rollout_table_csv",
      [](const std::filesystem::path& path, const std::optional<std::string>& baseline, bool text) {
        std::vector<analysis::Rollout> rollouts;
        {
          nb::gil_scoped_release release;
          rollouts = analysis::read_rollouts_csv(path);
        }
        return rollout_table(rollouts, baseline, text);
      },
      nb::arg("path"), nb::arg("baseline").none(), nb::arg("text"));
  s.def(
      "_rollout_table_rows",
      [](const std::vector<std::tuple<std::string, std::string, bool, std::optional<std::int64_t>>>& rows,
         const std::optional<std::string>& baseline, bool text) {
        std::vector<analysis::Rollout> rollouts;
        rollouts.reserve(rows.size());
        for (const auto& [method, task, success, stage] : rows)
          rollouts.push_back({method, task, success, stage});
        return rollout_table(rollouts, baseline, text);
      },
      nb::arg("rows"), nb::arg("baseline").none(), nb::arg("text"));
}

}  // namespace

nb::object to_python(const nlohmann::json& value) { return json_to_python(value); }
nb::object to_python(const nlohmann::ordered_json& value) { return json_to_python(value); }

}  // namespace gp::python

NB_MODULE(_core, m) {
  namespace nb = nanobind;
  m.doc() = "gazeprompt's C++ core (the same implementation as the gazeprompt CLI); see docs/python.md";
  m.attr("__version__") = gp::version();
  m.attr("git_commit") = gp::git_commit();
  // gp::UserError (bad input: a file, an argument, a value) with the CLI's message.
  nb::exception<gp::UserError>(m, "UserError", PyExc_ValueError).attr("__doc__") =
      "Bad input (a file, an argument, a value): the message the gazeprompt CLI prints.";
  gp::python::register_core(m);
  gp::python::register_stats(m);
  gp::python::register_data(m);
  gp::python::register_runtime(m);
}
