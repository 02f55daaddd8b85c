#pragma once
// The one error type of the server's fallible calls: a Problem (what kind of failure, a sentence
// for a person, and the places in the input it concerns as JSON Pointers) and Result<T>, which
// holds either a value or a Problem. The API turns a Problem into RFC 9457 problem+json; the CLI
// prints it. Exceptions are for programming errors only.
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace agv {

/// One thing wrong with an input, located by a JSON Pointer (RFC 6901) into it ("" = the whole).
struct Issue {
  std::string pointer;
  std::string detail;
  bool operator==(const Issue&) const = default;
};

struct Problem {
  /// The kind decides the HTTP status (status_of) and the CLI's exit code.
  enum class Kind {
    malformed,    ///< not the expected format at all (not JSON): 400, with `position`
    bad_request,  ///< wrong type at the top, a bad query parameter: 400
    invalid,      ///< well-formed but wrong in the places `issues` names: 422
    not_found,    ///< 404
    conflict,     ///< the state forbids it now (a vehicle in use, a run not paused): 409
    unavailable,  ///< the server cannot do it now (store failing, shutting down): 503
    internal,     ///< a fault of ours: 500
  };
  Kind kind = Kind::invalid;
  std::string detail;
  std::vector<Issue> issues;
  std::size_t position = 0;  ///< malformed: 1-based byte where reading stopped (0: not known)
  /// conflict: the alarms that must be acknowledged first (problem+json member `alarm_ids`).
  std::vector<std::int64_t> alarm_ids;

  static Problem of(Kind k, std::string detail, std::vector<Issue> issues = {}) {
    return Problem{k, std::move(detail), std::move(issues), 0, {}};
  }
};

/// The HTTP status of a problem kind.
constexpr int status_of(Problem::Kind k) {
  switch (k) {
    case Problem::Kind::malformed:
    case Problem::Kind::bad_request:
      return 400;
    case Problem::Kind::invalid:
      return 422;
    case Problem::Kind::not_found:
      return 404;
    case Problem::Kind::conflict:
      return 409;
    case Problem::Kind::unavailable:
      return 503;
    case Problem::Kind::internal:
      return 500;
  }
  return 500;
}

/// A value or the Problem that prevented it.
template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}            // NOLINT(google-explicit-constructor)
  Result(Problem problem) : v_(std::move(problem)) {}  // NOLINT(google-explicit-constructor)
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  // On a temporary Result the value is moved out, never referenced: `for (auto& x : f().value())`
  // and `f()->member` in a range-for would otherwise refer into a Result already destroyed.
  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T value() && { return std::get<0>(std::move(v_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T operator*() && { return std::move(*this).value(); }
  T* operator->() & { return &value(); }
  const T* operator->() const& { return &value(); }
  T* operator->() && = delete;
  const Problem& problem() const { return std::get<1>(v_); }
  Problem&& take_problem() && { return std::get<1>(std::move(v_)); }

 private:
  std::variant<T, Problem> v_;
};

/// Result of a call that returns nothing on success.
struct Ok {};
using Status = Result<Ok>;

}  // namespace agv
