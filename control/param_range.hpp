#pragma once
// Ranges of parameter fields, declared once per parameter struct as a table next to the struct
// (the field's key in a scenario file, its member, its range, a note). The struct's validate()
// checks and describes its fields from that table, and the scenario loader reads, writes and
// range-checks the same fields from the same table, so a range is stated in one place.
#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace agv {

/// An interval of admissible values, each end open, closed or absent (infinite). A non-finite
/// value is never admitted.
struct ParamRange {
  double lo = -std::numeric_limits<double>::infinity();
  bool lo_open = false;
  double hi = std::numeric_limits<double>::infinity();
  bool hi_open = false;

  bool admits(double v) const;
  /// The condition in words: "> 0", ">= 0", "< 0", "in (0, 1]"; "" when unbounded.
  std::string text() const;
};

inline constexpr double kUnbounded = std::numeric_limits<double>::infinity();
inline constexpr ParamRange kPositiveRange{0.0, true, kUnbounded, false};
inline constexpr ParamRange kNonNegativeRange{0.0, false, kUnbounded, false};
inline constexpr ParamRange kOpenUnitRange{0.0, true, 1.0, true};

/// One field of parameter struct T; exactly one of real, integer, boolean is set.
template <class T>
struct ParamField {
  const char* name = "";  ///< key in a scenario file, name in validate()'s messages
  double T::*real = nullptr;
  int T::*integer = nullptr;
  bool T::*boolean = nullptr;
  ParamRange range{};  ///< the values that make sense (numbers only)
  /// A narrower bound the implementation supports (array sizes, time steps); checked once the
  /// value is in `range`.
  ParamRange limit{};
  const char* note = nullptr;  ///< appended to validate()'s message, e.g. "(0 = derived)"

  double value(const T& v) const {
    return real != nullptr ? v.*real : static_cast<double>(v.*integer);
  }
  /// The first of range, limit that the value is outside of; nullptr when it is admitted.
  const ParamRange* violated(const T& v) const {
    if (boolean != nullptr) return nullptr;
    const double x = value(v);
    if (!range.admits(x)) return &range;
    return limit.admits(x) ? nullptr : &limit;
  }
  bool admits(const T& v) const { return violated(v) == nullptr; }
};

/// " " + note, or "" without one.
std::string param_note(const char* note);
/// "" for 1, else the factor and a middle dot ("2·").
std::string param_factor(double factor);

/// An ordering between two fields of T: `second` > factor·`first` (strict) or >= (not strict).
/// Checked only when both fields are in their ranges.
template <class T>
struct ParamOrder {
  const char* first = "";
  double T::*first_member = nullptr;
  const char* second = "";
  double T::*second_member = nullptr;
  bool strict = true;
  const char* note = nullptr;  ///< appended to the message, e.g. "for the hysteresis"
  double factor = 1.0;         ///< the bound is factor·first, e.g. 2·r_in_m

  /// The bound `second` is compared with.
  double bound(const T& v) const { return factor * (v.*first_member); }
  bool holds(const T& v) const {
    return strict ? v.*second_member > bound(v) : v.*second_member >= bound(v);
  }
  const char* relation() const { return strict ? ">" : ">="; }
  /// The bound in words: "capture_enter_m", "2·r_in_m".
  std::string bound_text() const { return param_factor(factor) + first; }
};

/// validate()'s messages from a struct's tables, fields first: "<name> must be <range>[ <note>]"
/// for a field out of its range (or limit), "<second> must be <relation> [factor·]<first>[ <note>]"
/// for an ordering that does not hold.
template <class T>
std::vector<std::string> check_params(const T& v, std::span<const ParamField<T>> fields,
                                      std::span<const ParamOrder<T>> orders = {}) {
  std::vector<std::string> e;
  auto field = [&](const char* name) -> const ParamField<T>* {
    for (const auto& f : fields)
      if (std::string_view(f.name) == name) return &f;
    return nullptr;
  };
  auto in_range = [&](const char* name) {
    const ParamField<T>* f = field(name);
    return f != nullptr && f->admits(v);
  };
  for (const auto& f : fields)
    if (const ParamRange* r = f.violated(v))
      e.push_back(std::string(f.name) + " must be " + r->text() + param_note(f.note));
  for (const auto& o : orders)
    if (in_range(o.first) && in_range(o.second) && !o.holds(v))
      e.push_back(std::string(o.second) + " must be " + o.relation() + " " + o.bound_text() +
                  param_note(o.note));
  return e;
}

}  // namespace agv
