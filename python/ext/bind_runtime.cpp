// gazeprompt._core: the streaming gaze predictor (runtime/streaming_predictor.h) and the gaze cue
// source around it (runtime/gaze_cue.h). The only translation unit that includes libtorch's
// headers. A run directory is loaded once per object; the GIL is released while a run loads and
// while a step runs.
#include <nanobind/stl/filesystem.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>

#include "common.h"
#include "core/error.h"
#include "model/device.h"
#include "model/predictor_run.h"
#include "runtime/gaze_cue.h"
#include "runtime/streaming_predictor.h"

namespace gp::python {
namespace {

namespace fs = std::filesystem;

std::shared_ptr<model::PredictorRun> load_run(const fs::path& run_dir, const std::string& device) {
  nb::gil_scoped_release release;
  return std::make_shared<model::PredictorRun>(
      model::load_predictor_run(run_dir, model::parse_device(device)));
}

// None: the run's readout alpha (model/readout.h), StreamingOptions' 0.
double check_alpha(std::optional<double> ema_alpha) {
  if (!ema_alpha) return 0.0;
  if (!(*ema_alpha > 0.0 && *ema_alpha <= 1.0))
    throw UserError("ema_alpha: must be in (0, 1] or None (the run's readout alpha), got " +
                    std::to_string(*ema_alpha));
  return *ema_alpha;
}

struct PyStreamingPredictor {
  std::shared_ptr<model::PredictorRun> run;
  std::unique_ptr<runtime::StreamingPredictor> predictor;
  std::mutex mutex;
  double last_step_seconds = 0.0;  // the last step()'s C++ call alone (bench/python_bench.py)
  PyStreamingPredictor(const fs::path& run_dir, const std::string& device, bool bf16,
                       std::optional<double> ema_alpha) {
    const double alpha = check_alpha(ema_alpha);
    run = load_run(run_dir, device);
    predictor = std::make_unique<runtime::StreamingPredictor>(
        run, runtime::StreamingOptions{.ema_alpha = alpha, .bf16 = bf16});
  }
};

struct PyGazeCue : PyCue {
  runtime::GazeCue* gaze;  // owned by PyCue::source
  explicit PyGazeCue(std::unique_ptr<runtime::GazeCue> cue) : PyCue(nullptr), gaze(cue.get()) {
    source = std::move(cue);
  }
  static std::unique_ptr<runtime::GazeCue> make(const fs::path& run_dir, const std::string& device, bool bf16,
                                                std::optional<double> ema_alpha, double min_confidence) {
    const double alpha = check_alpha(ema_alpha);
    if (!(min_confidence >= 0.0 && min_confidence <= 1.0))
      throw UserError("--min-confidence: must be in [0, 1], got " + std::to_string(min_confidence));
    runtime::GazeCueOptions o;
    o.streaming = runtime::StreamingOptions{.ema_alpha = alpha, .bf16 = bf16};
    o.min_confidence = min_confidence;
    auto run = load_run(run_dir, device);
    return std::make_unique<runtime::GazeCue>(std::move(run), o);
  }
};

nb::dict timings(const runtime::GazeStep& s) {
  nb::dict d;
  d["encode_ms"] = s.encode_ms;
  d["fuse_ms"] = s.fuse_ms;
  d["readout_ms"] = s.readout_ms;
  return d;
}

}  // namespace

void register_runtime(nb::module_& m) {
  nb::class_<runtime::GazeStep>(m, "GazeStep", "One streaming step's result (runtime/streaming_predictor.h).")
      .def_prop_ro(
          "gaze", [](const runtime::GazeStep& s) { return point_tuple(s.gaze); },
          "EMA-smoothed (x, y), frame pixels")
      .def_prop_ro(
          "raw", [](const runtime::GazeStep& s) { return point_tuple(s.raw); }, "soft-argmax before the EMA")
      .def_ro("confidence", &runtime::GazeStep::confidence, "[0, 1], comparable across runs")
      .def_ro("peak_mass", &runtime::GazeStep::peak_mass, "probability mass in the 3x3 around the peak")
      .def_ro("step_index", &runtime::GazeStep::step_index, "frames since reset()")
      .def_prop_ro("timings", &timings, "{'encode_ms', 'fuse_ms', 'readout_ms'}")
      .def("__repr__", [](const runtime::GazeStep& s) {
        char buf[160];
        std::snprintf(buf, sizeof buf,
                      "GazeStep(gaze=(%.2f, %.2f), raw=(%.2f, %.2f), confidence=%.3f, step_index=%lld)",
                      s.gaze.x, s.gaze.y, s.raw.x, s.raw.y, s.confidence,
                      static_cast<long long>(s.step_index));
        return std::string(buf);
      });

  nb::class_<PyStreamingPredictor>(
      m, "StreamingPredictor",
      "The streaming gaze predictor of a trained run (gazeprompt train's run "
      "directory): one forward per frame over a rolling cache of the last frames.")
      .def(nb::init<const fs::path&, const std::string&, bool, std::optional<double>>(), nb::arg("run_dir"),
           nb::arg("device") = "cpu", nb::arg("bf16") = runtime::StreamingOptions{}.bf16,
           nb::arg("ema_alpha") = nb::none())
      .def(
          "step",
          [](PyStreamingPredictor& self, const ReadableU8& frame) {
            FrameIn in;
            frame_in(frame, "frame", in);
            nb::gil_scoped_release release;
            std::lock_guard lock(self.mutex);
            const auto t0 = std::chrono::steady_clock::now();
            runtime::GazeStep result = self.predictor->step(in.view);
            self.last_step_seconds =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            return result;
          },
          nb::arg("frame"), "One step on an RGB frame (uint8 HWC, any size) -> GazeStep.")
      .def_ro("_last_step_seconds", &PyStreamingPredictor::last_step_seconds)
      .def(
          "reset",
          [](PyStreamingPredictor& self) {
            std::lock_guard lock(self.mutex);
            self.predictor->reset();
          },
          "A new episode: the frame cache and the EMA cleared.")
      .def(
          "set_instruction",
          [](PyStreamingPredictor& self, const std::string& instruction) {
            std::lock_guard lock(self.mutex);
            self.predictor->set_instruction(instruction);
          },
          nb::arg("instruction"), "Re-encoded (text tower) only when it differs from the last one.")
      .def_prop_ro("instruction", [](PyStreamingPredictor& self) { return self.predictor->instruction(); })
      .def_prop_ro("device", [](PyStreamingPredictor& self) { return self.predictor->device().str(); })
      .def_prop_ro(
          "dtype", [](PyStreamingPredictor& self) { return model::dtype_name(self.predictor->dtype()); },
          "\"bf16\" where the device has fast bf16 and bf16=True, else \"fp32\".")
      .def_prop_ro(
          "kernels", [](PyStreamingPredictor& self) { return self.predictor->kernels(); },
          "What runs the step, e.g. \"cpu bf16 (oneDNN + packed AMX GEMMs, amx_bf16)\" or \"cpu fp32\".")
      .def_prop_ro(
          "ema_alpha", [](PyStreamingPredictor& self) { return self.predictor->ema_alpha(); },
          "The readout EMA's alpha in use: the one given, else the run's (run.json readout.ema_alpha).")
      .def_prop_ro("text_encodings",
                   [](PyStreamingPredictor& self) { return self.predictor->text_encodings(); })
      .def(
          "probabilities",
          [](PyStreamingPredictor& self) {
            std::vector<float> p = self.predictor->last_probabilities();
            const std::size_t side =
                static_cast<std::size_t>(std::lround(std::sqrt(static_cast<double>(p.size()))));
            return to_numpy(std::move(p), {side, side});
          },
          "The last step's probabilities, float32 (224, 224).")
      .def(
          "_bench_step",
          [](PyStreamingPredictor& self, const ReadableU8& frame, int iterations) {
            FrameIn in;
            frame_in(frame, "frame", in);
            nb::gil_scoped_release release;
            std::lock_guard lock(self.mutex);
            const auto t0 = std::chrono::steady_clock::now();
            for (int i = 0; i < iterations; ++i) self.predictor->step(in.view);
            return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / iterations;
          },
          nb::arg("frame"), nb::arg("iterations"));

  nb::class_<PyGazeCue, PyCue>(m, "GazeCue",
                               "The predicted-gaze cue: a StreamingPredictor behind the CueSource interface; "
                               "cues below min_confidence carry no point (but keep the confidence).")
      .def(
          "__init__",
          [](PyGazeCue* self, const fs::path& run_dir, const std::string& device, bool bf16,
             std::optional<double> ema_alpha, double min_confidence) {
            new (self) PyGazeCue(PyGazeCue::make(run_dir, device, bf16, ema_alpha, min_confidence));
          },
          nb::arg("run_dir"), nb::arg("device") = "cpu", nb::arg("bf16") = runtime::StreamingOptions{}.bf16,
          nb::arg("ema_alpha") = nb::none(), nb::arg("min_confidence") = 0.0)
      .def_prop_ro(
          "last_step",
          [](PyGazeCue& self) {
            std::lock_guard lock(*self.mutex);
            return self.gaze->last_step();
          },
          "The GazeStep of the last next().");
}

}  // namespace gp::python
