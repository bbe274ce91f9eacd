// Numbers in messages: `digits` significant digits, as printf's %g writes them.
#pragma once
#include <cstdio>
#include <string>

namespace tubempc {

inline std::string significant(double v, int digits = 3) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

}  // namespace tubempc
