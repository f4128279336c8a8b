// HDF5 at the octvol boundary: RAII handles and the error stack turned into text.
//
// Callers never see a raw herr_t or hid_t failure: check() and the handle
// constructors throw the Error subclass the caller names, with HDF5's own stack
// appended. HDF5's automatic error printing is switched off once per process.
#pragma once

#include <hdf5.h>

#include <string>
#include <utility>

#include "format/error.h"

namespace octvol::h5 {

// Silences HDF5's default stack printing (we report errors ourselves). Idempotent.
void quietErrors();

// The current HDF5 error stack as one line, innermost message last; empty if none.
std::string errorStack();

// The errno of a refused system call that HDF5's stack reports, or 0.
int systemErrorIn(const std::string& stack);
// "what: <strerror(err)>", with what to do for a full disk or a file-size limit.
std::string systemErrorMessage(const std::string& what, int err);

// Throws for the HDF5 call that just failed: IoError(what + ": " + the system's
// reason) when the cause was a refused read or write (a full disk is not damage),
// else E(what + ": " + stack). Reading the stack clears it.
template <class E = FormatError>
[[noreturn]] inline void fail(const std::string& what) {
  const std::string stack = errorStack();
  if (const int err = systemErrorIn(stack)) throw IoError(systemErrorMessage(what, err));
  throw E(what + (stack.empty() ? "" : ": " + stack));
}

// fail<E>(what) when status < 0.
template <class E = FormatError>
inline void check(herr_t status, const std::string& what) {
  if (status < 0) fail<E>(what);
}

// An owned hid_t, closed with the matching H5?close.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, -1)), closer_(o.closer_) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, -1);
      closer_ = o.closer_;
    }
    return *this;
  }
  ~Handle() { reset(); }
  void reset() {
    if (id_ >= 0 && closer_) closer_(id_);
    id_ = -1;
  }
  // Gives the id up without closing it (to close it oneself and check the result: a
  // failed H5Fclose must not be followed by a second one, which HDF5 1.10 does not survive).
  hid_t release() { return std::exchange(id_, -1); }
  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

// Wraps a freshly returned id; throws E(what + stack) if it is negative.
template <class E = FormatError>
inline Handle own(hid_t id, Handle::Closer closer, const std::string& what) {
  if (id < 0) fail<E>(what);
  return Handle(id, closer);
}

inline Handle ownFile(hid_t id, const std::string& what) { return own(id, H5Fclose, what); }
inline Handle ownDataset(hid_t id, const std::string& what) { return own(id, H5Dclose, what); }
inline Handle ownSpace(hid_t id, const std::string& what) { return own(id, H5Sclose, what); }
inline Handle ownType(hid_t id, const std::string& what) { return own(id, H5Tclose, what); }
inline Handle ownPlist(hid_t id, const std::string& what) { return own(id, H5Pclose, what); }
inline Handle ownGroup(hid_t id, const std::string& what) { return own(id, H5Gclose, what); }
inline Handle ownAttr(hid_t id, const std::string& what) { return own(id, H5Aclose, what); }

}  // namespace octvol::h5
