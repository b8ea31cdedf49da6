#pragma once
// Helpers shared by the extension's translation units (python/ext): numpy arrays <-> gp image
// views and points, JSON documents -> Python objects, and the registration entry points.
//
// Images: uint8 arrays of shape (H, W, 3) (HWC, RGB). A frame that is only read is used in place
// whenever its channel stride is 1 and its pixel stride 3 (any row stride, e.g. a crop of a
// larger array); any other layout is copied once into a packed buffer. An image drawn into must
// have that layout (no copy can be written back).
// Points: (x, y) in the image's own pixels (core/image.h), float64 in and out, so a point handed
// from one call to the next (a cue to draw_crosshair) is exactly the one the C++ computed.
//
// Every helper here needs the GIL; the bindings release it only around the C++ work, after the
// arrays have been turned into raw views (no Python object is touched while it is released).

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/cue.h"
#include "core/image.h"

namespace gp::python {

namespace nb = nanobind;

// A writable uint8 array of any shape (checked by image_view) and a read-only one.
using WritableU8 = nb::ndarray<std::uint8_t, nb::device::cpu>;
using ReadableU8 = nb::ndarray<const std::uint8_t, nb::device::cpu>;

// "(224, 224, 3)" for error messages.
template <class Array>
std::string shape_text(const Array& a) {
  std::string s = "(";
  for (std::size_t i = 0; i < a.ndim(); ++i) {
    if (i) s += ", ";
    s += std::to_string(a.shape(i));
  }
  if (a.ndim() == 1) s += ",";
  s += ")";
  return s;
}

// Throws ValueError naming `what` unless the array is (H, W, 3) with H, W >= 1.
template <class Array>
void check_hwc(const Array& a, const char* what) {
  if (a.ndim() != 3 || a.shape(2) != 3 || a.shape(0) == 0 || a.shape(1) == 0) {
    throw nb::value_error((std::string(what) +
                           ": expected a uint8 array of shape (H, W, 3) (HWC, RGB), got shape " +
                           shape_text(a))
                              .c_str());
  }
}

// The array as an ImageView, in place; ValueError naming `what` when its layout is not HWC with
// packed pixels (channel stride 1, pixel stride 3, positive row stride).
ImageView image_view(const WritableU8& a, const char* what);

// A frame to read: a view of the array in place, or of a packed copy when its layout needs one.
struct FrameIn {
  ConstImageView view;
  ImageRGB8 copy;
  FrameIn() = default;
  FrameIn(const FrameIn&) = delete;
  FrameIn& operator=(const FrameIn&) = delete;
};
void frame_in(const ReadableU8& a, const char* what, FrameIn& out);

// (x, y) from any Python sequence of two numbers (tuple, list, numpy array); TypeError naming
// `what` otherwise.
Vec2 point_from(nb::handle xy, const char* what);
nb::object point_or_none(const std::optional<Vec2>& p);
nb::object float_or_none(const std::optional<double>& v);
nb::tuple point_tuple(Vec2 p);

// A numpy array owning `values` (moved), of the given shape.
template <class T>
nb::ndarray<nb::numpy, T> to_numpy(std::vector<T>&& values, std::initializer_list<std::size_t> shape) {
  auto* heap = new std::vector<T>(std::move(values));
  nb::capsule owner(heap, [](void* p) noexcept { delete static_cast<std::vector<T>*>(p); });
  return nb::ndarray<nb::numpy, T>(heap->data(), shape, owner);
}
// An (H, W, 3) uint8 numpy array owning the image (moved).
nb::ndarray<nb::numpy, std::uint8_t> image_to_numpy(ImageRGB8&& image);

// JSON documents as plain Python objects (dict, list, str, int, float, bool, None).
nb::object to_python(const nlohmann::json& value);
nb::object to_python(const nlohmann::ordered_json& value);

// A cue source as Python sees it (gazeprompt.CueSource and its subclasses): the C++ source,
// shared with the CueStreams built on it, and a mutex that serialises calls from several Python
// threads (the C++ source is not thread-safe and the GIL is released while it runs).
struct PyCue {
  std::shared_ptr<CueSource> source;
  std::shared_ptr<std::mutex> mutex = std::make_shared<std::mutex>();
  explicit PyCue(std::shared_ptr<CueSource> s) : source(std::move(s)) {}
  virtual ~PyCue() = default;
};

// Registration, one per translation unit (module.cpp calls them).
void register_data(nb::module_& m);     // bind_data.cpp: datasets, the sim world
void register_runtime(nb::module_& m);  // bind_runtime.cpp: the streaming predictor, GazeCue

}  // namespace gp::python
