// Keyword arguments to the flags' spelling: the module hands the library the same
// text (RenderArgs, BuildFlags) that octrender and octbuild read from their command
// lines, so every value is checked, and refused, by the same code with the same
// message. Each function names the keyword in its TypeError when a value's Python
// type cannot be meant for it; what a value means is the library's to judge.
#pragma once

#include <pybind11/pybind11.h>

#include <cstdint>
#include <functional>
#include <map>
#include <string>

namespace octvol::python {

namespace py = pybind11;

// A str as it is (os.PathLike through os.fspath); a number as the shortest text that
// reads back as the same double (an int as its digits); a sequence of numbers joined
// by ',', and a sequence of sequences with ':' between them, so that (512, 512) is
// "512,512" and ((0, 0, 0), (64, 64, 32)) is "0,0,0:64,64,32", as --subvolume reads it.
std::string listText(py::handle value, const std::string& keyword);
// A str or os.PathLike.
std::string textArg(py::handle value, const std::string& keyword);
// A real number (int or float, NumPy's included; not bool).
double realArg(py::handle value, const std::string& keyword);
// A whole number (int or NumPy integer; not bool), as int64 (beyond it: ValueError).
int64_t wholeArg(py::handle value, const std::string& keyword);
// An int in int's range; beyond it, a ValueError naming the keyword.
int intArg(py::handle value, const std::string& keyword);
// True or False (NumPy's bool too).
bool flagArg(py::handle value, const std::string& keyword);

// The keywords a call takes, each with what it does with its value.
using KeywordTable = std::map<std::string, std::function<void(py::handle)>>;
// Calls the entry of each keyword in `kwargs`. A keyword in `refused` raises TypeError
// with its reason; any other unknown keyword raises TypeError naming it (and the
// closest known one, when one is close), as Python does for a misspelt argument.
void applyKeywords(const py::kwargs& kwargs, const KeywordTable& table,
                   const std::map<std::string, std::string>& refused, const std::string& function);

}  // namespace octvol::python
