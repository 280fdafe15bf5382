// Errors raised by the motionrecon core.
//
// Every failure that a caller can cause (a malformed file, a wrong shape, an
// unknown joint name, a non-finite number) is reported by throwing one of the
// exceptions below *before* any output is written. The core never aborts the
// process on bad input. The Python bindings translate `InvalidArgument` and
// `FileFormatError` into Python exceptions that derive from `ValueError`.
#pragma once

#include <stdexcept>
#include <string>

namespace motionrecon {

// Base class of every error thrown by the library.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A function argument is inconsistent or out of range. The message names the
// argument, what was received and what is expected.
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

// A file could not be read or parsed. `path()` is the file as given by the
// caller; `line()` is the 1-based line of the problem, or 0 when the problem
// concerns the whole file (e.g. it cannot be opened). `what()` reads
// "<path>:<line>: <problem>. <how to fix it>" ("<path>: ..." when line is 0).
class FileFormatError : public Error {
 public:
  FileFormatError(std::string path, int line, const std::string& message);
  const std::string& path() const { return path_; }
  int line() const { return line_; }

 private:
  std::string path_;
  int line_;
};

}  // namespace motionrecon
