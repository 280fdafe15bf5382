#include "motionrecon/status.h"

namespace motionrecon {

FileFormatError::FileFormatError(std::string path, int line, const std::string& message)
    : Error(path + ":" + std::to_string(line) + ": " + message), path_(std::move(path)),
      line_(line) {}

}  // namespace motionrecon
