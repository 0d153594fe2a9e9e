// Typed errors of graspvision.
//
// Convention (STYLE.md §4): a *bad call* (an argument outside its documented domain) throws
// InvalidArgument; a *bad file or bad data* (a YAML field missing, an image that does not decode)
// throws DataError; a broken invariant inside graspvision throws InternalError. A negative result
// that depends on the data (tool not found, target out of reach, too few inliers) is never an
// exception: it is reported in the task's result struct. The CLI maps these types to exit codes
// in one place (cli/main.cc): InvalidArgument -> 2, DataError -> 3, InternalError -> 4.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace graspvision {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A function was called with arguments outside its documented domain (a usage error).
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

// An input file or the data in it is missing, malformed or inconsistent. The message names the
// file and the field ("rig.yaml: T must be 3x1, got 1x2").
class DataError : public Error {
 public:
  using Error::Error;
};

// An invariant of graspvision itself is broken: a bug, never the user's fault.
class InternalError : public Error {
 public:
  using Error::Error;
};

namespace detail {
template <typename... Args>
std::string Concat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}
}  // namespace detail

}  // namespace graspvision

// GV_CHECK_ARG(cond, msg...) throws InvalidArgument with the concatenated message when cond is
// false; GV_CHECK_DATA does the same with DataError. Both are for conditions a caller can cause.
#define GV_CHECK_ARG(cond, ...)                                                   \
  do {                                                                            \
    if (!(cond)) throw ::graspvision::InvalidArgument(::graspvision::detail::Concat(__VA_ARGS__)); \
  } while (0)
#define GV_CHECK_DATA(cond, ...)                                                  \
  do {                                                                            \
    if (!(cond)) throw ::graspvision::DataError(::graspvision::detail::Concat(__VA_ARGS__)); \
  } while (0)
