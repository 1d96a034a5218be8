// The wirepose Python extension (wirepose._wirepose): layouts, the online
// estimator, whole runs (estimate), the estimator options table, and the
// helpers of binding.h. The simulator, calibration and layout tools are bound
// in tools.cc. docs/PYTHON.md is the user's guide.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <time.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "common/file_util.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"
#include "estimator/pose_estimator.h"
#include "io/estimate_run.h"
#include "io/estimator_options.h"
#include "python/binding.h"

namespace wirepose {
namespace python {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// ---------------------------------------------------------------- helpers

[[noreturn]] void ThrowValueError(const std::string& message) { throw py::value_error(message); }
[[noreturn]] void ThrowTypeError(const std::string& message) { throw py::type_error(message); }

void ThrowIfError(const Status& status) {
  if (status.ok()) return;
  switch (status.code()) {
    case StatusCode::kInvalidArgument:
      throw py::value_error(status.message());
    case StatusCode::kNotFound:
      PyErr_SetString(PyExc_FileNotFoundError, status.message().c_str());
      throw py::error_already_set();
    case StatusCode::kIoError:
      PyErr_SetString(PyExc_OSError, status.message().c_str());
      throw py::error_already_set();
    default:
      throw std::runtime_error(status.message());
  }
}

py::array_t<double, py::array::c_style> DoubleArray(py::handle obj, const char* what, int ndim) {
  using Out = py::array_t<double, py::array::c_style>;
  // Fast path: already a C-contiguous float64 array (the per-sample update).
  if (Out::check_(obj)) {
    Out a = py::reinterpret_borrow<Out>(obj);
    if (a.ndim() != ndim) {
      ThrowValueError(std::string(what) + ": expected a " + std::to_string(ndim) +
                      "-D array, got " + std::to_string(a.ndim()) + "-D");
    }
    return a;
  }
  py::array a;
  if (py::isinstance<py::array>(obj)) {
    a = py::reinterpret_borrow<py::array>(obj);
  } else {
    try {
      a = py::module_::import("numpy").attr("asarray")(obj);
    } catch (py::error_already_set& e) {
      if (e.matches(PyExc_ValueError) || e.matches(PyExc_TypeError))
        ThrowValueError(std::string(what) + ": not an array of numbers (" + e.what() + ")");
      throw;
    }
  }
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u') {
    ThrowTypeError(std::string(what) + ": expected numbers, got an array of dtype " +
                   std::string(py::str(a.dtype())));
  }
  if (a.ndim() != ndim) {
    ThrowValueError(std::string(what) + ": expected a " + std::to_string(ndim) + "-D array, got " +
                    std::to_string(a.ndim()) + "-D");
  }
  auto converted = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!converted) ThrowTypeError(std::string(what) + ": cannot convert to float64");
  return converted;
}

bool IsPathLike(py::handle obj) {
  return py::isinstance<py::str>(obj) || py::hasattr(obj, "__fspath__");
}

std::string PathString(py::handle obj, const char* what) {
  if (!IsPathLike(obj))
    ThrowTypeError(std::string(what) + ": expected a path (str or os.PathLike)");
  py::object p = py::module_::import("os").attr("fspath")(obj);
  if (!py::isinstance<py::str>(p)) ThrowTypeError(std::string(what) + ": expected a str path");
  return p.cast<std::string>();
}

std::u32string DecodeUtf8(const std::string& s) {
  std::u32string out;
  out.reserve(s.size());
  size_t i = 0;
  while (i < s.size()) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    int len = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
    char32_t cp = len == 1 ? c : len == 2 ? (c & 0x1f) : len == 3 ? (c & 0x0f) : (c & 0x07);
    bool ok = len > 0 && i + len <= s.size();
    for (int k = 1; ok && k < len; ++k) {
      const unsigned char d = static_cast<unsigned char>(s[i + k]);
      ok = (d >> 6) == 2;
      cp = (cp << 6) | (d & 0x3f);
    }
    if (!ok) {
      out.push_back(0xfffd);
      ++i;
      continue;
    }
    out.push_back(cp);
    i += len;
  }
  return out;
}

void StringColumn::Add(const std::string& s) {
  if (last_ >= 0 && s == last_text_) {
    codes_.push_back(static_cast<uint32_t>(last_));
    return;
  }
  auto it = index_.find(s);
  uint32_t code;
  if (it == index_.end()) {
    code = static_cast<uint32_t>(uniques_.size());
    index_.emplace(s, code);
    uniques_.push_back(DecodeUtf8(s));
  } else {
    code = it->second;
  }
  codes_.push_back(code);
  last_ = static_cast<int>(code);
  last_text_ = s;
}

py::array StringColumn::ToNumpy() const {
  size_t width = 1;
  for (const std::u32string& u : uniques_) width = std::max(width, u.size());
  py::array out(py::dtype("<U" + std::to_string(width)),
                std::vector<py::ssize_t>{static_cast<py::ssize_t>(codes_.size())});
  if (codes_.empty()) return out;
  char32_t* data = static_cast<char32_t*>(out.mutable_data());
  std::memset(data, 0, codes_.size() * width * sizeof(char32_t));
  for (size_t i = 0; i < codes_.size(); ++i) {
    const std::u32string& u = uniques_[codes_[i]];
    std::memcpy(data + i * width, u.data(), u.size() * sizeof(char32_t));
  }
  return out;
}

std::string LayoutRepr(const Layout& layout) {
  return "Layout(name=" + std::string(py::repr(py::str(layout.name))) + ", units='" +
         LengthUnitName(layout.units) + "', anchors=" + std::to_string(layout.anchors.size()) +
         ", attachments=" + std::to_string(layout.attachments.size()) +
         ", transducers=" + std::to_string(layout.transducers.size()) + ")";
}

namespace {

// ---------------------------------------------------------------- options

bool IsNumpyBool(py::handle v) {
  py::object np = py::module_::import("numpy");
  return py::isinstance(v, np.attr("bool_"));
}

OptionValue ToOptionValue(const std::string& name, py::handle v) {
  if (PyBool_Check(v.ptr()) || IsNumpyBool(v))
    return OptionValue::Bool(PyObject_IsTrue(v.ptr()) == 1);
  if (py::isinstance<py::str>(v)) return OptionValue::Text(v.cast<std::string>());
  if (PyFloat_Check(v.ptr()) || PyLong_Check(v.ptr()) ||
      (PyNumber_Check(v.ptr()) && !PySequence_Check(v.ptr()))) {
    const double d = PyFloat_AsDouble(v.ptr());
    if (d == -1.0 && PyErr_Occurred()) throw py::error_already_set();
    return OptionValue::Number(d);
  }
  if (PySequence_Check(v.ptr()) && !py::isinstance<py::bytes>(v)) {
    py::sequence seq = py::reinterpret_borrow<py::sequence>(v);
    if (seq.size() == 2) {
      double xy[2];
      for (int k = 0; k < 2; ++k) {
        py::object e = seq[k];
        if (PyBool_Check(e.ptr()) || !PyNumber_Check(e.ptr())) break;
        xy[k] = PyFloat_AsDouble(e.ptr());
        if (xy[k] == -1.0 && PyErr_Occurred()) throw py::error_already_set();
        if (k == 1) return OptionValue::Vector2(xy[0], xy[1]);
      }
    }
  }
  ThrowTypeError("estimator option \"" + name +
                 "\": " + std::string(py::str(py::type::handle_of(v).attr("__name__"))) +
                 " is not a number, bool, str or (x, y) pair");
}

// Keyword arguments to options; keys in `skip` are not options.
PoseEstimatorOptions OptionsFromKwargs(const py::kwargs& kwargs,
                                       const std::vector<std::string>& skip = {}) {
  PoseEstimatorOptions options;
  for (const auto& item : kwargs) {
    const std::string name = py::str(item.first);
    if (std::find(skip.begin(), skip.end(), name) != skip.end()) continue;
    ThrowIfError(SetEstimatorOption(name, ToOptionValue(name, item.second), &options));
  }
  return options;
}

py::object OptionToPython(const EstimatorOptionField& f, const PoseEstimatorOptions& o) {
  const OptionValue v = GetEstimatorOption(f, o);
  switch (f.type) {
    case OptionType::kDouble:
      return py::float_(v.number);
    case OptionType::kInt:
      return py::int_(static_cast<long long>(v.number));
    case OptionType::kBool:
      return py::bool_(v.flag);
    case OptionType::kLoss:
      return py::str(v.text);
    case OptionType::kVector2:
      return py::make_tuple(v.vector[0], v.vector[1]);
  }
  return py::none();
}

py::dict OptionsDict(const PoseEstimatorOptions& o) {
  py::dict d;
  for (const EstimatorOptionField& f : EstimatorOptionFields()) d[f.name] = OptionToPython(f, o);
  return d;
}

// "name (type, default D): meaning" per option, for docstrings.
std::string OptionsDoc() {
  std::string doc;
  const PoseEstimatorOptions defaults;
  for (const EstimatorOptionField& f : EstimatorOptionFields()) {
    doc += "    " + std::string(f.name) + " (" + OptionTypeName(f.type) + ", default " +
           OptionValueToString(GetEstimatorOption(f, defaults)) + "): " + f.meaning + "\n";
  }
  return doc;
}

// ---------------------------------------------------------------- layout

// Rows of N numbers (points: N = 3; bearing biases: N = 2) to and from an
// (n x N) array.
template <int N>
py::array_t<double> Points(const std::vector<Eigen::Matrix<double, N, 1>>& p) {
  py::array_t<double> a({static_cast<py::ssize_t>(p.size()), py::ssize_t{N}});
  auto m = a.mutable_unchecked<2>();
  for (size_t i = 0; i < p.size(); ++i)
    for (int k = 0; k < N; ++k) m(i, k) = p[i][k];
  return a;
}

template <int N = 3>
std::vector<Eigen::Matrix<double, N, 1>> PointsFrom(py::handle obj, const char* what,
                                                    size_t count) {
  auto a = DoubleArray(obj, what, 2);
  if (static_cast<size_t>(a.shape(0)) != count || a.shape(1) != N) {
    ThrowValueError(std::string(what) + ": expected shape (" + std::to_string(count) + ", " +
                    std::to_string(N) + "), got (" + std::to_string(a.shape(0)) + ", " +
                    std::to_string(a.shape(1)) + ")");
  }
  std::vector<Eigen::Matrix<double, N, 1>> out(count);
  auto r = a.unchecked<2>();
  for (size_t i = 0; i < count; ++i)
    for (int k = 0; k < N; ++k) out[i][k] = r(i, k);
  return out;
}

Eigen::Vector3d Xyz(py::handle obj, const char* what) {
  auto a = DoubleArray(obj, what, 1);
  if (a.shape(0) != 3) ThrowValueError(std::string(what) + ": expected 3 numbers (x, y, z)");
  return Eigen::Vector3d(a.at(0), a.at(1), a.at(2));
}

// Per-transducer numbers.
py::array_t<double> TransducerColumn(const Layout& l, double Transducer::*member) {
  py::array_t<double> a(static_cast<py::ssize_t>(l.transducers.size()));
  for (size_t i = 0; i < l.transducers.size(); ++i) a.mutable_at(i) = l.transducers[i].*member;
  return a;
}

void SetTransducerColumn(Layout& l, double Transducer::*member, py::handle obj, const char* what) {
  auto a = DoubleArray(obj, what, 1);
  if (static_cast<size_t>(a.shape(0)) != l.transducers.size()) {
    ThrowValueError(std::string(what) + ": expected " + std::to_string(l.transducers.size()) +
                    " values (one per transducer), got " + std::to_string(a.shape(0)));
  }
  for (size_t i = 0; i < l.transducers.size(); ++i) l.transducers[i].*member = a.at(i);
}

Layout LayoutFromJson(const std::string& text, const std::string& source) {
  Layout layout;
  ThrowIfError(ParseLayoutJson(text, source, &layout));
  return layout;
}

void BindLayout(py::module_& m) {
  py::class_<Layout>(m, "Layout", R"doc(
An installation of draw-wire transducers: anchors on the ground (local frame),
attachments on the machine (machine frame), transducers joining one anchor to
one attachment. Lengths in the layout's units ('ft', 'in' or 'm').

Read one with wirepose.load_layout(path) or Layout.from_json / from_dict
(FORMATS.md JSON, validated), or build one in code:

    layout = wirepose.Layout(name="bench", units="m")
    layout.add_anchor("A1", (0.0, -1.0, 0.0))
    layout.add_attachment("M1", (0.5, 0.0, 0.0))
    layout.add_transducer("T1", "A1", "M1", range=10.0, sigma=0.002)
    ...
    layout.validate()          # ValueError naming the problem
    layout.save("layout.json")

Arrays (copies; assign a whole array of the same shape to change them):
anchors (n_anchors x 3), attachments (n_attachments x 3), range, sigma,
zero_length, scale (one per transducer), calibration (n x 2: offset_v,
slope_v_per_unit; NaN rows for transducers without one). Ids are lists of str;
transducer_anchor / transducer_attachment give each transducer's indices.
)doc")
      .def(py::init([](const std::string& name, const std::string& units, double time_offset_s) {
             Layout l;
             l.name = name;
             if (!ParseLengthUnit(units, &l.units))
               ThrowValueError("units: expected 'ft', 'in' or 'm', got '" + units + "'");
             l.time_offset_s = time_offset_s;
             return l;
           }),
           py::kw_only(), py::arg("name") = "", py::arg("units") = "ft",
           py::arg("time_offset_s") = 0.0, "An empty layout; add points and transducers.")
      .def_static("from_json", &LayoutFromJson, py::arg("text"), py::arg("source") = "<string>",
                  "Parses and validates FORMATS.md layout JSON text (ValueError naming the key).")
      .def_static(
          "from_dict",
          [](py::dict d) {
            const std::string text =
                py::module_::import("json").attr("dumps")(d).cast<std::string>();
            return LayoutFromJson(text, "<dict>");
          },
          py::arg("d"), "A layout from a dict shaped like the FORMATS.md JSON (validated).")
      .def(
          "to_json", [](const Layout& l) { return LayoutToJson(l); },
          "The FORMATS.md JSON text (what save() writes).")
      .def(
          "to_dict",
          [](const Layout& l) {
            return py::module_::import("json").attr("loads")(LayoutToJson(l));
          },
          "The layout as a dict shaped like its JSON.")
      .def(
          "save",
          [](const Layout& l, py::object path) {
            ThrowIfError(ValidateLayout(l, "layout"));
            const std::string p = PathString(path, "path");
            ThrowIfError(SaveLayout(l, p));
          },
          py::arg("path"), "Validates, then writes the JSON file atomically.")
      .def(
          "validate", [](const Layout& l) { ThrowIfError(ValidateLayout(l, "layout")); },
          "Raises ValueError naming the first rule broken (ids, finite numbers, sigma and "
          "range > 0, at least three transducers, distinct points).")
      .def(
          "add_anchor",
          [](Layout& l, const std::string& id, py::object xyz) {
            l.anchors.push_back({id, Xyz(xyz, "xyz")});
            return static_cast<int>(l.anchors.size()) - 1;
          },
          py::arg("id"), py::arg("xyz"), "Adds an anchor (local frame); returns its index.")
      .def(
          "add_attachment",
          [](Layout& l, const std::string& id, py::object xyz) {
            l.attachments.push_back({id, Xyz(xyz, "xyz")});
            return static_cast<int>(l.attachments.size()) - 1;
          },
          py::arg("id"), py::arg("xyz"), "Adds an attachment (machine frame); returns its index.")
      .def(
          "add_transducer",
          [](Layout& l, const std::string& id, const std::string& anchor,
             const std::string& attachment, double range, double sigma, double zero_length,
             double scale, py::object calibration) {
            Transducer t;
            t.id = id;
            t.anchor = l.AnchorIndex(anchor);
            t.attachment = l.AttachmentIndex(attachment);
            if (t.anchor < 0)
              ThrowValueError("add_transducer " + id + ": no anchor '" + anchor + "'");
            if (t.attachment < 0)
              ThrowValueError("add_transducer " + id + ": no attachment '" + attachment + "'");
            t.range = range;
            t.sigma = sigma;
            t.zero_length = zero_length;
            t.scale = scale;
            if (!calibration.is_none()) {
              auto c = DoubleArray(calibration, "calibration", 1);
              if (c.shape(0) != 2)
                ThrowValueError("calibration: expected (offset_v, slope_v_per_unit)");
              t.calibration = VoltageCalibration{c.at(0), c.at(1)};
            }
            l.transducers.push_back(t);
            return static_cast<int>(l.transducers.size()) - 1;
          },
          py::arg("id"), py::arg("anchor"), py::arg("attachment"), py::kw_only(), py::arg("range"),
          py::arg("sigma"), py::arg("zero_length") = 0.0, py::arg("scale") = 1.0,
          py::arg("calibration") = py::none(),
          "Adds a transducer joining two existing points by id: distance = zero_length + "
          "scale * reading; calibration = (offset_v, slope_v_per_unit) for volt readings. "
          "Returns its index.")
      .def_property(
          "name", [](const Layout& l) { return l.name; },
          [](Layout& l, const std::string& v) { l.name = v; })
      .def_property(
          "units", [](const Layout& l) { return std::string(LengthUnitName(l.units)); },
          [](Layout& l, const std::string& v) {
            if (!ParseLengthUnit(v, &l.units))
              ThrowValueError("units: expected 'ft', 'in' or 'm', got '" + v + "'");
          },
          "'ft', 'in' or 'm': the unit of every length and reading.")
      .def_property(
          "time_offset_s", [](const Layout& l) { return l.time_offset_s; },
          [](Layout& l, double v) { l.time_offset_s = v; })
      .def_property(
          "footprint",
          [](const Layout& l) -> py::object {
            if (!l.footprint) return py::none();
            const Footprint& f = *l.footprint;
            return py::make_tuple(py::make_tuple(f.x_min, f.x_max), py::make_tuple(f.y_min, f.y_max));
          },
          [](Layout& l, py::object v) {
            if (v.is_none()) {
              l.footprint.reset();
              return;
            }
            auto a = DoubleArray(v, "footprint", 2);
            if (a.shape(0) != 2 || a.shape(1) != 2)
              ThrowValueError("footprint: expected ((x_min, x_max), (y_min, y_max)) or None");
            l.footprint = Footprint{a.at(0, 0), a.at(0, 1), a.at(1, 0), a.at(1, 1)};
          },
          "The rectangle the machine rests on, ((x_min, x_max), (y_min, y_max)) in the machine "
          "frame, or None (docs/formats.md: the seam's floor prior); validate() checks it.")
      .def_property_readonly("anchor_ids",
                             [](const Layout& l) {
                               std::vector<std::string> ids;
                               for (const Anchor& a : l.anchors) ids.push_back(a.id);
                               return ids;
                             })
      .def_property_readonly("attachment_ids",
                             [](const Layout& l) {
                               std::vector<std::string> ids;
                               for (const Attachment& a : l.attachments) ids.push_back(a.id);
                               return ids;
                             })
      .def_property_readonly("transducer_ids",
                             [](const Layout& l) {
                               std::vector<std::string> ids;
                               for (const Transducer& t : l.transducers) ids.push_back(t.id);
                               return ids;
                             })
      .def_property(
          "anchors",
          [](const Layout& l) {
            std::vector<Eigen::Vector3d> p;
            for (const Anchor& a : l.anchors) p.push_back(a.xyz_local);
            return Points(p);
          },
          [](Layout& l, py::object v) {
            const auto p = PointsFrom(v, "anchors", l.anchors.size());
            for (size_t i = 0; i < p.size(); ++i) l.anchors[i].xyz_local = p[i];
          },
          "Anchor positions, local frame (n_anchors x 3).")
      .def_property(
          "attachments",
          [](const Layout& l) {
            std::vector<Eigen::Vector3d> p;
            for (const Attachment& a : l.attachments) p.push_back(a.xyz_machine);
            return Points(p);
          },
          [](Layout& l, py::object v) {
            const auto p = PointsFrom(v, "attachments", l.attachments.size());
            for (size_t i = 0; i < p.size(); ++i) l.attachments[i].xyz_machine = p[i];
          },
          "Attachment positions, machine frame (n_attachments x 3).")
      .def_property(
          "bearing_biases",
          [](const Layout& l) {
            std::vector<Eigen::Vector2d> p;
            for (const Attachment& a : l.attachments) p.push_back(a.bearing_bias);
            return Points(p);
          },
          [](Layout& l, py::object v) {
            const auto p = PointsFrom<2>(v, "bearing_biases", l.attachments.size());
            for (size_t i = 0; i < p.size(); ++i) l.attachments[i].bearing_bias = p[i];
          },
          "Each attachment's bearing bias [c2, s2] (layout units; n_attachments x 2): its "
          "cables read c2 cos 2psi + s2 sin 2psi more, psi the anchor's bearing in the machine "
          "frame (docs/CALIBRATION.md, 'Bearing bias').")
      .def_property_readonly(
          "transducer_anchor",
          [](const Layout& l) {
            py::array_t<int> a(static_cast<py::ssize_t>(l.transducers.size()));
            for (size_t i = 0; i < l.transducers.size(); ++i)
              a.mutable_at(i) = l.transducers[i].anchor;
            return a;
          },
          "Index into anchors of each transducer's anchor.")
      .def_property_readonly(
          "transducer_attachment",
          [](const Layout& l) {
            py::array_t<int> a(static_cast<py::ssize_t>(l.transducers.size()));
            for (size_t i = 0; i < l.transducers.size(); ++i)
              a.mutable_at(i) = l.transducers[i].attachment;
            return a;
          },
          "Index into attachments of each transducer's attachment.")
      .def_property(
          "range", [](const Layout& l) { return TransducerColumn(l, &Transducer::range); },
          [](Layout& l, py::object v) { SetTransducerColumn(l, &Transducer::range, v, "range"); },
          "Full-scale travel per transducer.")
      .def_property(
          "sigma", [](const Layout& l) { return TransducerColumn(l, &Transducer::sigma); },
          [](Layout& l, py::object v) { SetTransducerColumn(l, &Transducer::sigma, v, "sigma"); },
          "1-sigma length error per transducer.")
      .def_property(
          "zero_length",
          [](const Layout& l) { return TransducerColumn(l, &Transducer::zero_length); },
          [](Layout& l, py::object v) {
            SetTransducerColumn(l, &Transducer::zero_length, v, "zero_length");
          },
          "Anchor-to-attachment distance at reading 0, per transducer.")
      .def_property(
          "scale", [](const Layout& l) { return TransducerColumn(l, &Transducer::scale); },
          [](Layout& l, py::object v) { SetTransducerColumn(l, &Transducer::scale, v, "scale"); },
          "Scale per transducer: distance = zero_length + scale * reading.")
      .def_property(
          "calibration",
          [](const Layout& l) {
            py::array_t<double> a({static_cast<py::ssize_t>(l.transducers.size()), py::ssize_t{2}});
            auto m = a.mutable_unchecked<2>();
            for (size_t i = 0; i < l.transducers.size(); ++i) {
              const auto& c = l.transducers[i].calibration;
              m(i, 0) = c ? c->offset_v : kNan;
              m(i, 1) = c ? c->slope_v_per_unit : kNan;
            }
            return a;
          },
          [](Layout& l, py::object v) {
            auto a = DoubleArray(v, "calibration", 2);
            if (static_cast<size_t>(a.shape(0)) != l.transducers.size() || a.shape(1) != 2)
              ThrowValueError("calibration: expected shape (" +
                              std::to_string(l.transducers.size()) + ", 2)");
            for (size_t i = 0; i < l.transducers.size(); ++i) {
              if (std::isnan(a.at(i, 0)) && std::isnan(a.at(i, 1)))
                l.transducers[i].calibration.reset();
              else
                l.transducers[i].calibration = VoltageCalibration{a.at(i, 0), a.at(i, 1)};
            }
          },
          "Volts-to-reading lines (n x 2: offset_v, slope_v_per_unit); a NaN row: none.")
      .def_property_readonly("num_transducers", &Layout::num_transducers)
      .def("__len__", &Layout::num_transducers)
      .def("__repr__", &LayoutRepr)
      .def("copy", [](const Layout& l) { return Layout(l); })
      .def("__copy__", [](const Layout& l) { return Layout(l); })
      .def(
          "__deepcopy__", [](const Layout& l, py::dict) { return Layout(l); }, py::arg("memo"))
      .def("__eq__",
           [](const Layout& a, const Layout& b) { return LayoutToJson(a) == LayoutToJson(b); })
      .def(py::pickle([](const Layout& l) { return LayoutToJson(l); },
                      [](const std::string& text) { return LayoutFromJson(text, "<pickle>"); }));

  m.def(
      "load_layout",
      [](py::object path) {
        const std::string p = PathString(path, "path");
        Layout layout;
        ThrowIfError(LoadLayout(p, &layout));
        return layout;
      },
      py::arg("path"),
      "Reads and validates a layout JSON file (FORMATS.md). FileNotFoundError when it cannot "
      "be opened, ValueError naming the key when it is wrong.");
}

// ---------------------------------------------------------------- estimator

struct Report {
  PoseReport r;
  std::shared_ptr<const std::vector<std::string>> ids;
  bool valid() const { return r.status != PoseStatus::kInvalid; }
};

double SigmaOf(double variance) {
  if (!std::isfinite(variance) || variance < 0) return kNan;
  return std::sqrt(variance);
}

std::vector<std::string> SplitIds(const std::string& joined) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start < joined.size()) {
    size_t end = joined.find(';', start);
    if (end == std::string::npos) end = joined.size();
    if (end > start) out.push_back(joined.substr(start, end - start));
    start = end + 1;
  }
  return out;
}

struct Estimator {
  std::unique_ptr<PoseEstimator> estimator;
  std::shared_ptr<const std::vector<std::string>> ids;
  Eigen::VectorXd values;
};

const char kEstimatorDoc[] = R"doc(
The online estimator: one update(t, readings) per sample gives a PoseReport.

    est = wirepose.PoseEstimator(layout, max_gap_s=2.0, check_rate=False)
    r = est.update(0.0, [10.03, 12.88, 12.88, 10.03])   # layout units, NaN = missing
    if r.status == "ok": use(r.pose, r.covariance)

readings: one value per layout transducer in layout order (a sequence or a
1-D NumPy array; NaN = missing). The estimator is stateful (tracker, fault
history): feed samples in time order; reset() forgets the state.

Options are keywords named exactly as the C++ PoseEstimatorOptions members
(pose_estimator.h); an unknown name or a refused value is a ValueError naming
it, a value of the wrong Python type a TypeError. estimator.options gives them
all back as a dict. The options:
)doc";

void BindEstimator(py::module_& m) {
  py::class_<Report>(m, "PoseReport", R"doc(
What PoseEstimator.update returns for one sample (a copy: it stays valid).

status: 'ok' (all usable readings used and consistent), 'excluded' (faulty
transducers isolated and left out; the pose is valid), 'alarm' (the readings
disagree and the fault cannot be isolated: do not trust the pose), 'invalid'
(no pose). As in the poses CSV, an 'invalid' report has NaN pose, sigmas and
covariance. pose, covariance and sigmas are in the order (x, y, heading_rad),
lengths in layout units.
)doc")
      .def_property_readonly("t", [](const Report& r) { return r.r.t; })
      .def_property_readonly("status", [](const Report& r) { return PoseStatusName(r.r.status); })
      .def_property_readonly("x", [](const Report& r) { return r.valid() ? r.r.pose.x : kNan; })
      .def_property_readonly("y", [](const Report& r) { return r.valid() ? r.r.pose.y : kNan; })
      .def_property_readonly(
          "heading_rad", [](const Report& r) { return r.valid() ? r.r.pose.heading_rad : kNan; })
      .def_property_readonly(
          "heading_deg",
          [](const Report& r) { return r.valid() ? RadToDeg(r.r.pose.heading_rad) : kNan; })
      .def_property_readonly(
          "pose",
          [](const Report& r) {
            py::array_t<double> a(3);
            a.mutable_at(0) = r.valid() ? r.r.pose.x : kNan;
            a.mutable_at(1) = r.valid() ? r.r.pose.y : kNan;
            a.mutable_at(2) = r.valid() ? r.r.pose.heading_rad : kNan;
            return a;
          },
          "(x, y, heading_rad) as a NumPy array; NaN when invalid.")
      .def_property_readonly(
          "covariance",
          [](const Report& r) {
            py::array_t<double> a({3, 3});
            auto mm = a.mutable_unchecked<2>();
            for (int i = 0; i < 3; ++i)
              for (int j = 0; j < 3; ++j) mm(i, j) = r.valid() ? r.r.covariance(i, j) : kNan;
            return a;
          },
          "3 x 3 covariance of (x, y, heading_rad); NaN when invalid.")
      .def_property_readonly(
          "sigmas",
          [](const Report& r) {
            py::array_t<double> a(3);
            for (int i = 0; i < 3; ++i)
              a.mutable_at(i) = r.valid() ? SigmaOf(r.r.covariance(i, i)) : kNan;
            return a;
          },
          "1-sigma of (x, y, heading_rad): the covariance's diagonal, square-rooted.")
      .def_property_readonly(
          "hpl", [](const Report& r) { return r.r.hpl; },
          "Horizontal protection level (layout units; inf without "
          "redundancy, NaN when invalid).")
      .def_property_readonly("heading_pl_rad", [](const Report& r) { return r.r.heading_pl_rad; })
      .def_property_readonly("heading_pl_deg",
                             [](const Report& r) { return RadToDeg(r.r.heading_pl_rad); })
      .def_property_readonly(
          "excluded", [](const Report& r) { return SplitIds(r.r.excluded_ids); },
          "Ids left out for this sample (any reason).")
      .def_property_readonly("message", [](const Report& r) { return r.r.message; })
      .def_property_readonly("transducer_ids", [](const Report& r) { return *r.ids; })
      .def_property_readonly(
          "used",
          [](const Report& r) {
            py::array_t<bool> a(static_cast<py::ssize_t>(r.r.transducers.size()));
            for (size_t i = 0; i < r.r.transducers.size(); ++i)
              a.mutable_at(i) = r.r.transducers[i].used;
            return a;
          },
          "Per transducer: used in the reported fit.")
      .def_property_readonly(
          "residuals",
          [](const Report& r) {
            py::array_t<double> a(static_cast<py::ssize_t>(r.r.transducers.size()));
            for (size_t i = 0; i < r.r.transducers.size(); ++i)
              a.mutable_at(i) = r.r.transducers[i].residual;
            return a;
          },
          "Per transducer: reading - predicted reading at the pose (layout units; NaN "
          "without a reading).")
      .def_property_readonly(
          "normalized_residuals",
          [](const Report& r) {
            py::array_t<double> a(static_cast<py::ssize_t>(r.r.transducers.size()));
            for (size_t i = 0; i < r.r.transducers.size(); ++i)
              a.mutable_at(i) = r.r.transducers[i].normalized_residual;
            return a;
          },
          "Per transducer: standardised residual (Baarda's w for a used one).")
      .def_property_readonly(
          "reasons",
          [](const Report& r) {
            std::vector<std::string> v;
            for (const TransducerReport& t : r.r.transducers) v.push_back(t.reason);
            return v;
          },
          "Per transducer: '' when used, else missing, under_range, over_range, rate, "
          "isolated, recovering or unused.")
      .def_property_readonly("num_used", [](const Report& r) { return r.r.num_used; })
      .def_property_readonly("chi2", [](const Report& r) { return r.r.chi2; })
      .def_property_readonly("dof", [](const Report& r) { return r.r.dof; })
      .def_property_readonly("chi2_threshold", [](const Report& r) { return r.r.chi2_threshold; })
      .def_property_readonly("prior_used", [](const Report& r) { return r.r.prior_used; })
      .def_property_readonly("undetected_error_sigmas",
                             [](const Report& r) { return r.r.undetected_error_sigmas; })
      .def_property_readonly("alarm_held", [](const Report& r) { return r.r.alarm_held; })
      .def_property_readonly("restarted", [](const Report& r) { return r.r.restarted; })
      .def("__repr__", [](const Report& r) {
        char buf[256];
        std::snprintf(buf, sizeof(buf),
                      "PoseReport(t=%.6g, status='%s', x=%.6g, y=%.6g, heading_deg=%.6g, "
                      "hpl=%.4g, excluded=%s)",
                      r.r.t, PoseStatusName(r.r.status), r.valid() ? r.r.pose.x : kNan,
                      r.valid() ? r.r.pose.y : kNan,
                      r.valid() ? RadToDeg(r.r.pose.heading_rad) : kNan, r.r.hpl,
                      std::string(py::repr(py::cast(SplitIds(r.r.excluded_ids)))).c_str());
        return std::string(buf);
      });

  static const std::string* estimator_doc = new std::string(kEstimatorDoc + OptionsDoc());
  py::class_<Estimator>(m, "PoseEstimator", estimator_doc->c_str())
      .def(py::init([](const Layout& layout, py::kwargs kwargs) {
             const PoseEstimatorOptions options = OptionsFromKwargs(kwargs);
             auto e = std::make_unique<Estimator>();
             e->estimator = std::make_unique<PoseEstimator>(layout, options);
             ThrowIfError(e->estimator->status());
             auto ids = std::make_shared<std::vector<std::string>>();
             for (const Transducer& t : layout.transducers) ids->push_back(t.id);
             e->ids = ids;
             e->values.resize(layout.num_transducers());
             return e;
           }),
           py::arg("layout"),
           "PoseEstimator(layout, **options): ValueError for an invalid layout or option.")
      .def(
          "update",
          [](Estimator& e, double t, py::object readings) {
            auto a = DoubleArray(readings, "readings", 1);
            if (a.shape(0) != e.values.size()) {
              ThrowValueError("readings: " + std::to_string(a.shape(0)) + " values for " +
                              std::to_string(e.values.size()) + " transducers");
            }
            std::memcpy(e.values.data(), a.data(), sizeof(double) * e.values.size());
            Report r{e.estimator->Update(t, e.values), e.ids};
            return r;
          },
          py::arg("t"), py::arg("readings"),
          "One sample at time t (s): readings in layout units, one per transducer in layout "
          "order, NaN = missing. Returns a PoseReport. A non-finite or decreasing t gives an "
          "'invalid' report (the state is kept); a wrong number of readings is a ValueError.")
      .def(
          "reset", [](Estimator& e) { e.estimator->Reset(); },
          "Forgets the track and every transducer's history.")
      .def_property_readonly(
          "layout", [](const Estimator& e) { return e.estimator->layout(); },
          "A copy of the estimator's layout.")
      .def_property_readonly(
          "options", [](const Estimator& e) { return OptionsDict(e.estimator->options()); },
          "Every option's value, by name.")
      .def("__repr__", [](const Estimator& e) {
        return "PoseEstimator(" + LayoutRepr(e.estimator->layout()) + ")";
      });

  m.def(
      "estimator_options",
      []() {
        py::list out;
        const PoseEstimatorOptions defaults;
        for (const EstimatorOptionField& f : EstimatorOptionFields()) {
          py::dict d;
          d["name"] = f.name;
          d["type"] = OptionTypeName(f.type);
          d["default"] = OptionToPython(f, defaults);
          d["meaning"] = f.meaning;
          out.append(d);
        }
        return out;
      },
      "The estimator options table: one dict (name, type, default, meaning) per option, the "
      "same table the C++ tools use (io/estimator_options.h).");
}

// ---------------------------------------------------------------- estimate

struct RunInput {
  py::array_t<double, py::array::c_style> t;
  py::array_t<double, py::array::c_style> readings;
  int n = 0;
  int m = 0;
};

RunInput CheckRun(const Layout& layout, py::handle t_obj, py::handle readings_obj) {
  ThrowIfError(ValidateLayout(layout, "layout"));
  RunInput in;
  in.t = DoubleArray(t_obj, "t", 1);
  in.readings = DoubleArray(readings_obj, "readings", 2);
  in.n = static_cast<int>(in.t.shape(0));
  in.m = layout.num_transducers();
  if (in.readings.shape(0) != in.n || in.readings.shape(1) != in.m) {
    ThrowValueError("readings: expected shape (" + std::to_string(in.n) + ", " +
                    std::to_string(in.m) + ") (len(t) rows x one column per transducer), got (" +
                    std::to_string(in.readings.shape(0)) + ", " +
                    std::to_string(in.readings.shape(1)) + ")");
  }
  // The readings CSV's rules (io/readings_csv.h): finite times, never backwards.
  const double* t = in.t.data();
  for (int i = 0; i < in.n; ++i) {
    if (!std::isfinite(t[i]))
      ThrowValueError("t[" + std::to_string(i) + "] = " + std::to_string(t[i]) +
                      ": time is not a finite number");
    if (i > 0 && t[i] < t[i - 1])
      ThrowValueError("t[" + std::to_string(i) + "]: time goes backwards (" + std::to_string(t[i]) +
                      " after " + std::to_string(t[i - 1]) + ")");
  }
  return in;
}

// The text of a poses CSV field (io/poses_csv.cc AppendText): ',' -> ';',
// line breaks -> ' '.
std::string CsvText(const std::string& s) {
  std::string out = s;
  for (char& c : out) {
    if (c == ',')
      c = ';';
    else if (c == '\n' || c == '\r')
      c = ' ';
  }
  return out;
}

const char kEstimateDoc[] = R"doc(
estimate(layout, t, readings, *, volts=False, **options) -> dict

A whole run in one call: the wirepose_estimate app's loop (one PoseEstimator,
one update per row) on t (n,) and readings (n x m, layout units or volts with
volts=True, NaN = missing), with the GIL released. Returns a dict of NumPy
arrays keyed by the poses CSV's columns, in its order:
  t, x, y, heading_deg, sigma_x, sigma_y, sigma_heading_deg, status, excluded,
  hpl, heading_pl_deg, then res_<id>, nres_<id>, why_<id> per transducer, and
  message.
Numbers are the doubles the app formats (NaN pose and sigmas on 'invalid'
rows); status, excluded, why_* and message are str arrays (message unaltered:
the CSV replaces ',' by ';'). Times must be finite and non-decreasing, as in a
readings CSV (ValueError naming the row). Options as for PoseEstimator.
)doc";

py::dict Estimate(const Layout& layout, py::object t_obj, py::object readings_obj,
                  py::kwargs kwargs) {
  bool volts = false;
  if (kwargs.contains("volts")) volts = kwargs["volts"].cast<bool>();
  const PoseEstimatorOptions options = OptionsFromKwargs(kwargs, {"volts"});
  RunInput in = CheckRun(layout, t_obj, readings_obj);
  if (volts) {
    for (const Transducer& tr : layout.transducers)
      if (!tr.calibration)
        ThrowValueError("volts: transducer \"" + tr.id +
                        "\" has no calibration in the layout (calibration.offset_v, "
                        "calibration.slope_v_per_unit)");
  }
  const int n = in.n, m = in.m;
  enum { kT, kX, kY, kHeading, kSx, kSy, kSh, kHpl, kHeadingPl, kNumeric };
  std::vector<py::array_t<double>> numeric;
  for (int k = 0; k < kNumeric; ++k) numeric.emplace_back(n);
  py::array_t<double> res({m, n}), nres({m, n});
  std::vector<double*> col(kNumeric);
  for (int k = 0; k < kNumeric; ++k) col[k] = numeric[k].mutable_data();
  double* res_data = res.mutable_data();
  double* nres_data = nres.mutable_data();
  StringColumn status, excluded, message;
  std::vector<StringColumn> why(m);
  status.Reserve(n);
  excluded.Reserve(n);
  message.Reserve(n);
  for (StringColumn& w : why) w.Reserve(n);
  Status failure;
  {
    py::gil_scoped_release release;
    PoseEstimator estimator(layout, options);
    failure = estimator.status();
    Eigen::VectorXd values(m);
    const double* t = in.t.data();
    const double* r = in.readings.data();
    for (int i = 0; i < n && failure.ok(); ++i) {
      std::memcpy(values.data(), r + static_cast<size_t>(i) * m, sizeof(double) * m);
      if (volts) {
        failure = VoltsToReadings(layout, &values);
        if (!failure.ok()) break;
      }
      const PoseReport& rep = estimator.Update(t[i], values);
      const bool valid = rep.status != PoseStatus::kInvalid;
      col[kT][i] = rep.t;
      col[kX][i] = valid ? rep.pose.x : kNan;
      col[kY][i] = valid ? rep.pose.y : kNan;
      col[kHeading][i] = valid ? RadToDeg(rep.pose.heading_rad) : kNan;
      col[kSx][i] = valid ? SigmaOf(rep.covariance(0, 0)) : kNan;
      col[kSy][i] = valid ? SigmaOf(rep.covariance(1, 1)) : kNan;
      col[kSh][i] = valid ? RadToDeg(SigmaOf(rep.covariance(2, 2))) : kNan;
      col[kHpl][i] = rep.hpl;
      col[kHeadingPl][i] = RadToDeg(rep.heading_pl_rad);
      status.Add(PoseStatusName(rep.status));
      excluded.Add(rep.excluded_ids);
      message.Add(rep.message);
      for (int j = 0; j < m; ++j) {
        const TransducerReport& tr = rep.transducers[j];
        res_data[static_cast<size_t>(j) * n + i] = tr.residual;
        nres_data[static_cast<size_t>(j) * n + i] = tr.normalized_residual;
        why[j].Add(tr.reason);
      }
    }
  }
  ThrowIfError(failure);
  py::dict out;
  out["t"] = numeric[kT];
  out["x"] = numeric[kX];
  out["y"] = numeric[kY];
  out["heading_deg"] = numeric[kHeading];
  out["sigma_x"] = numeric[kSx];
  out["sigma_y"] = numeric[kSy];
  out["sigma_heading_deg"] = numeric[kSh];
  out["status"] = status.ToNumpy();
  out["excluded"] = excluded.ToNumpy();
  out["hpl"] = numeric[kHpl];
  out["heading_pl_deg"] = numeric[kHeadingPl];
  py::object res_obj = res, nres_obj = nres;
  for (int j = 0; j < m; ++j) {
    const std::string id = CsvText(layout.transducers[j].id);
    out[py::str("res_" + id)] = res_obj[py::int_(j)];
    out[py::str("nres_" + id)] = nres_obj[py::int_(j)];
    out[py::str("why_" + id)] = why[j].ToNumpy();
  }
  out["message"] = message.ToNumpy();
  return out;
}

// CPU seconds of this thread (time.thread_time() on the Python side).
double ThreadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// Thread CPU seconds of the bare C++ Update loop over the rows (no result
// kept): the reference of the per-call overhead benchmark
// (bench/python_bench.py). CPU time, not wall time, so that other processes
// on a loaded machine do not count.
double CppUpdateLoopSeconds(const Layout& layout, py::object t_obj, py::object readings_obj,
                            py::kwargs kwargs) {
  const PoseEstimatorOptions options = OptionsFromKwargs(kwargs);
  RunInput in = CheckRun(layout, t_obj, readings_obj);
  PoseEstimator estimator(layout, options);
  ThrowIfError(estimator.status());
  Eigen::VectorXd values(in.m);
  double checksum = 0;
  py::gil_scoped_release release;
  const double start = ThreadCpuSeconds();
  for (int i = 0; i < in.n; ++i) {
    std::memcpy(values.data(), in.readings.data() + static_cast<size_t>(i) * in.m,
                sizeof(double) * in.m);
    checksum += estimator.Update(in.t.data()[i], values).pose.x;
  }
  const double end = ThreadCpuSeconds();
  volatile double sink = checksum;  // keeps the loop
  (void)sink;
  return end - start;
}

}  // namespace

}  // namespace python
}  // namespace wirepose

PYBIND11_MODULE(_wirepose, m) {
  namespace py = pybind11;
  using namespace wirepose::python;
  m.doc() =
      "wirepose: the pose of a machine from the lengths of cables tied to it (the C++ "
      "library's Python binding; docs/PYTHON.md).";
  BindLayout(m);
  BindEstimator(m);
  m.def("estimate", &Estimate, py::arg("layout"), py::arg("t"), py::arg("readings"), kEstimateDoc);
  m.def("_cpp_update_loop_seconds", &CppUpdateLoopSeconds, py::arg("layout"), py::arg("t"),
        py::arg("readings"),
        "Benchmark helper: thread CPU seconds of the bare C++ PoseEstimator::Update loop.");
  BindTools(m);
}
