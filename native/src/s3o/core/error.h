// Errors of the native library. Every failure reaches the caller as one of these
// exceptions, carrying one sentence a user understands (naming the file or setting at
// fault); the library never aborts or exits, so that Blender survives any input.
#pragma once

#include <stdexcept>
#include <string>

namespace s3o {

// Base of all S3O errors: something went wrong inside the library (exit code 1).
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// The input is at fault: a missing or unreadable file, a bad setting, masks that do not
// match the frames (exit code 2). The message names the file or setting.
class InputError : public Error {
 public:
  explicit InputError(const std::string& message) : Error(message) {}
};

// The user cancelled the work through the cancel token (exit code 130 from the CLI).
class Cancelled : public Error {
 public:
  Cancelled() : Error("cancelled by the user") {}
};

// Throws InputError(message) unless condition holds; for option Check() functions.
inline void require(bool condition, const std::string& message) {
  if (!condition) throw InputError(message);
}

}  // namespace s3o
