#include "motionrecon/status.h"

namespace motionrecon {

FileFormatError::FileFormatError(std::string path, int line, const std::string& message)
    : Error(path + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " + message),
      path_(std::move(path)),
      line_(line) {}

}  // namespace motionrecon
