// Helpers shared by the Python binding's two translation units (module.cc:
// layout, estimator, estimate; tools.cc: simulator, calibration, layout
// design): Status to Python exceptions, NumPy argument checks, string columns.
//
// Exceptions (docs/PYTHON.md): kInvalidArgument -> ValueError, kNotFound ->
// FileNotFoundError, kIoError -> OSError, any other failed Status ->
// RuntimeError; an argument of the wrong type or dtype -> TypeError. The
// message is the Status's message, unchanged.
#ifndef WIREPOSE_PYTHON_BINDING_H_
#define WIREPOSE_PYTHON_BINDING_H_

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"

namespace wirepose {
namespace python {

namespace py = pybind11;

// Throws the Python exception for a failed status (nothing when ok).
void ThrowIfError(const Status& status);
[[noreturn]] void ThrowValueError(const std::string& message);
[[noreturn]] void ThrowTypeError(const std::string& message);

// `obj` as a C-contiguous float64 NumPy array of `ndim` dimensions (a copy
// when it is not one already). Integer and float dtypes are converted;
// anything else (bool, complex, str, object) is a TypeError, a wrong number
// of dimensions a ValueError naming `what`.
py::array_t<double, py::array::c_style> DoubleArray(py::handle obj, const char* what, int ndim);

// A path argument (str or os.PathLike) as a string; TypeError otherwise.
std::string PathString(py::handle obj, const char* what);
bool IsPathLike(py::handle obj);

// Strings collected without the GIL, turned into one NumPy '<U' array with
// the GIL held. Repeated values are stored once.
class StringColumn {
 public:
  void Reserve(size_t n) { codes_.reserve(n); }
  void Add(const std::string& s);
  // Shape (size,), dtype '<U{longest}' (at least 1).
  py::array ToNumpy() const;
  size_t size() const { return codes_.size(); }

 private:
  std::vector<std::u32string> uniques_;
  std::unordered_map<std::string, uint32_t> index_;
  std::vector<uint32_t> codes_;
  int last_ = -1;
  std::string last_text_;
};

// UTF-8 to code points (an invalid byte becomes U+FFFD).
std::u32string DecodeUtf8(const std::string& s);

// Python's text of a Layout: its name and counts.
std::string LayoutRepr(const Layout& layout);

// The tools' bindings (tools.cc).
void BindTools(py::module_& m);

}  // namespace python
}  // namespace wirepose

#endif  // WIREPOSE_PYTHON_BINDING_H_
