// Setup-time errors. Exceptions are used only while building problems and reading
// configuration; the real-time paths return statuses instead (see status.hpp).
#pragma once
#include <stdexcept>
#include <string>

namespace tubempc {

/// Invalid user data (model, configuration, options). The message names the item.
class InvalidInput : public std::invalid_argument {
 public:
  explicit InvalidInput(const std::string& what) : std::invalid_argument(what) {}
};

}  // namespace tubempc
