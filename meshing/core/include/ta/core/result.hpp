#pragma once
// The one mechanism for expected failures across terrain-atlas: Result<T>
// carries either a value or an Error {code, where, detail}. `where` is the
// field path ("pose.q") or the stage ("decimate") the error belongs to.
// Reading the value of an error is a programming bug and asserts.

#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace ta {

enum class ErrorCode {
  kInvalid,        // the input is malformed or out of range
  kNotFound,       // the thing asked for does not exist
  kConflict,       // it exists with other content (same id, other payload)
  kPrecondition,   // a stale version (If-Match)
  kBusy,           // a bounded resource is full; retry later
  kUnauthorized,   // no valid credentials
  kForbidden,      // valid credentials, wrong role
  kTooLarge,       // past a documented size limit
  kCorrupt,        // stored data failed its checksum or decode
  kIo,             // the file system or database failed
  kUnsupported,    // well-formed but not something we handle
  kUnprocessable,  // well-formed and of a kind we handle, but unusable: a scan
                   // that cannot be meshed, a time outside what we store
  kInternal,       // a third-party library failed unexpectedly
};

// Stable lower-case name of a code, used in logs, JSON and exit messages.
const char* errorCodeName(ErrorCode code);

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string where;
  std::string detail;

  static Error invalid(std::string where, std::string detail) {
    return {ErrorCode::kInvalid, std::move(where), std::move(detail)};
  }
  static Error notFound(std::string where, std::string detail) {
    return {ErrorCode::kNotFound, std::move(where), std::move(detail)};
  }
  static Error conflict(std::string where, std::string detail) {
    return {ErrorCode::kConflict, std::move(where), std::move(detail)};
  }
  static Error precondition(std::string where, std::string detail) {
    return {ErrorCode::kPrecondition, std::move(where), std::move(detail)};
  }
  static Error busy(std::string where, std::string detail) {
    return {ErrorCode::kBusy, std::move(where), std::move(detail)};
  }
  static Error unauthorized(std::string where, std::string detail) {
    return {ErrorCode::kUnauthorized, std::move(where), std::move(detail)};
  }
  static Error forbidden(std::string where, std::string detail) {
    return {ErrorCode::kForbidden, std::move(where), std::move(detail)};
  }
  static Error tooLarge(std::string where, std::string detail) {
    return {ErrorCode::kTooLarge, std::move(where), std::move(detail)};
  }
  static Error corrupt(std::string where, std::string detail) {
    return {ErrorCode::kCorrupt, std::move(where), std::move(detail)};
  }
  static Error io(std::string where, std::string detail) {
    return {ErrorCode::kIo, std::move(where), std::move(detail)};
  }
  static Error unsupported(std::string where, std::string detail) {
    return {ErrorCode::kUnsupported, std::move(where), std::move(detail)};
  }
  static Error unprocessable(std::string where, std::string detail) {
    return {ErrorCode::kUnprocessable, std::move(where), std::move(detail)};
  }
  static Error internal(std::string where, std::string detail) {
    return {ErrorCode::kInternal, std::move(where), std::move(detail)};
  }

  // "where: detail", the form printed by tools and logged by the server.
  std::string message() const { return where.empty() ? detail : where + ": " + detail; }
};

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}      // NOLINT: implicit by design
  Result(Error error) : v_(std::move(error)) {}  // NOLINT: implicit by design

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }

  T& value() & {
    assert(ok() && "value() of an error Result");
    return std::get<0>(v_);
  }
  const T& value() const& {
    assert(ok() && "value() of an error Result");
    return std::get<0>(v_);
  }
  T&& value() && {
    assert(ok() && "value() of an error Result");
    return std::get<0>(std::move(v_));
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  const Error& error() const {
    assert(!ok() && "error() of a successful Result");
    return std::get<1>(v_);
  }
  Error&& takeError() && {
    assert(!ok() && "error() of a successful Result");
    return std::get<1>(std::move(v_));
  }

 private:
  std::variant<T, Error> v_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(std::move(error)), ok_(false) {}  // NOLINT: implicit by design

  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const {
    assert(!ok_ && "error() of a successful Result");
    return error_;
  }
  Error&& takeError() && {
    assert(!ok_ && "error() of a successful Result");
    return std::move(error_);
  }

 private:
  Error error_;
  bool ok_ = true;
};

using Status = Result<void>;

}  // namespace ta

// Propagate an error from an expression returning Result<...>.
#define TA_CONCAT_INNER(a, b) a##b
#define TA_CONCAT(a, b) TA_CONCAT_INNER(a, b)
#define TA_RETURN_IF_ERROR(expr)                                    \
  do {                                                              \
    auto ta_status_ = (expr);                                       \
    if (!ta_status_.ok()) return std::move(ta_status_).takeError(); \
  } while (0)
// TA_ASSIGN_OR_RETURN(auto x, f()); declares x from f()'s value or returns its error.
#define TA_ASSIGN_OR_RETURN(lhs, expr) \
  TA_ASSIGN_OR_RETURN_IMPL(TA_CONCAT(ta_r_, __LINE__), lhs, expr)
#define TA_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr)    \
  auto tmp = (expr);                                \
  if (!tmp.ok()) return std::move(tmp).takeError(); \
  lhs = std::move(tmp).value()
