#pragma once
/// @file
/// The one error type of the render library.
#include <stdexcept>
#include <string>

namespace formations::render {

/// Thrown when rendering cannot be set up or an input is invalid: a missing mesh or font file
/// (the message names the path), a GL context that does not initialise, a bad option value.
class RenderError : public std::runtime_error {
 public:
  /// Wraps `message`, which names the file, option or backend concerned.
  explicit RenderError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace formations::render
