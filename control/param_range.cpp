#include "control/param_range.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>

namespace agv {
namespace {

/// Up to 12 significant digits, no trailing zeros ("0.5", "7200").
std::string number(double v) {
  std::ostringstream o;
  o << std::setprecision(12) << v;
  return o.str();
}

}  // namespace

bool ParamRange::admits(double v) const {
  return std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
}

std::string ParamRange::text() const {
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  if (has_lo && has_hi)
    return std::string("in ") + (lo_open ? "(" : "[") + number(lo) + ", " + number(hi) +
           (hi_open ? ")" : "]");
  if (has_lo) return (lo_open ? "> " : ">= ") + number(lo);
  if (has_hi) return (hi_open ? "< " : "<= ") + number(hi);
  return "";
}

std::string param_note(const char* note) {
  return note == nullptr ? std::string() : std::string(" ") + note;
}

std::string param_factor(double factor) {
  return factor == 1.0 ? std::string() : number(factor) + "·";
}

}  // namespace agv
