#include "python/arguments.h"

#include <charconv>
#include <climits>
#include <vector>

namespace octvol::python {

namespace {

bool isBool(py::handle v) {
  return PyBool_Check(v.ptr()) || py::isinstance(v, py::module_::import("numpy").attr("bool_"));
}

bool isWhole(py::handle v) { return !isBool(v) && PyIndex_Check(v.ptr()); }

bool isReal(py::handle v) {
  return !isBool(v) && !py::isinstance<py::str>(v) && PyNumber_Check(v.ptr()) &&
         (PyIndex_Check(v.ptr()) || PyFloat_Check(v.ptr()) || py::hasattr(v, "__float__"));
}

[[noreturn]] void wrongType(py::handle v, const std::string& keyword, const std::string& wanted) {
  throw py::type_error(keyword + " must be " + wanted + ", not " +
                       std::string(py::str(py::type::of(v).attr("__name__"))));
}

// A double as the shortest text that reads back as it (what std::from_chars reads).
std::string realText(double v) {
  char text[64];
  const auto [end, ec] = std::to_chars(text, text + sizeof text, v);
  return std::string(text, ec == std::errc() ? end : text);
}

std::string numberText(py::handle v, const std::string& keyword, const std::string& wanted) {
  if (isWhole(v)) return std::string(py::str(py::int_(py::reinterpret_borrow<py::object>(v))));
  if (isReal(v)) return realText(realArg(v, keyword));
  wrongType(v, keyword, wanted);
}

}  // namespace

std::string textArg(py::handle value, const std::string& keyword) {
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  if (py::hasattr(value, "__fspath__"))
    return py::module_::import("os").attr("fspath")(value).cast<std::string>();
  wrongType(value, keyword, "a str");
}

std::string listText(py::handle value, const std::string& keyword) {
  const std::string wanted = "a str, a number or a sequence of numbers";
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  if (!py::isinstance<py::sequence>(value) && !py::hasattr(value, "__array__"))
    return numberText(value, keyword, wanted);
  std::string text;
  const py::sequence items = py::module_::import("builtins").attr("list")(value);
  for (size_t i = 0; i < items.size(); ++i) {
    const py::object item = items[i];
    if (!py::isinstance<py::str>(item) &&
        (py::isinstance<py::sequence>(item) || py::hasattr(item, "__array__")) && !isReal(item)) {
      const py::sequence inner = py::module_::import("builtins").attr("list")(item);
      if (i > 0) text += ':';
      for (size_t j = 0; j < inner.size(); ++j)
        text += (j > 0 ? "," : "") + numberText(inner[j], keyword, wanted);
    } else {
      text += (i > 0 ? "," : "") + numberText(item, keyword, wanted);
    }
  }
  return text;
}

double realArg(py::handle value, const std::string& keyword) {
  if (!isReal(value)) wrongType(value, keyword, "a number");
  const double v = PyFloat_AsDouble(value.ptr());
  if (v == -1.0 && PyErr_Occurred()) throw py::error_already_set();
  return v;
}

int64_t wholeArg(py::handle value, const std::string& keyword) {
  if (!isWhole(value)) wrongType(value, keyword, "an int");
  int overflow = 0;
  const py::object index = py::reinterpret_steal<py::object>(PyNumber_Index(value.ptr()));
  if (!index) throw py::error_already_set();
  const long long v = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
  if (overflow)
    throw py::value_error(keyword + " " + std::string(py::str(index)) + " is out of range");
  return int64_t(v);
}

int intArg(py::handle value, const std::string& keyword) {
  const int64_t v = wholeArg(value, keyword);
  if (v < INT_MIN || v > INT_MAX)
    throw py::value_error(keyword + " " + std::to_string(v) + " is out of range");
  return int(v);
}

bool flagArg(py::handle value, const std::string& keyword) {
  if (!isBool(value)) wrongType(value, keyword, "True or False");
  return py::bool_(py::reinterpret_borrow<py::object>(value));
}

void applyKeywords(const py::kwargs& kwargs, const KeywordTable& table,
                   const std::map<std::string, std::string>& refused, const std::string& function) {
  for (const auto& [key, value] : kwargs) {
    const std::string name = py::str(key);
    if (const auto it = table.find(name); it != table.end()) {
      it->second(value);
      continue;
    }
    if (const auto it = refused.find(name); it != refused.end())
      throw py::type_error(function + " takes no keyword argument '" + name + "': " + it->second);
    py::list known;
    for (const auto& [k, f] : table) known.append(k);
    const py::list close = py::module_::import("difflib").attr("get_close_matches")(name, known, 1);
    throw py::type_error(
        function + " got an unexpected keyword argument '" + name + "'" +
        (close.empty() ? std::string() : "; did you mean '" + close[0].cast<std::string>() + "'?"));
  }
}

}  // namespace octvol::python
