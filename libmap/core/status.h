// Status and StatusOr<T>: how every expected failure (bad input, I/O, corruption, cancellation)
// travels through libmap. Library code never prints and never exits; callers at one boundary
// (mapctl, navd) turn a non-OK Status into a message and an exit code.
// Thread safety: value types, safe to copy between threads.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace vmap {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,    // the caller's input is malformed (options, CSV, YAML, images)
  kNotFound,           // a named file, sequence or record does not exist
  kAlreadyExists,      // e.g. a sequence name already present
  kIoError,            // the operating system refused a read or write
  kCorruption,         // stored data is damaged (database, blob, referenced file changed)
  kNotSupported,       // e.g. a database written by a newer vmap
  kFailedPrecondition, // state does not allow the operation
  kCancelled,          // the user interrupted the operation
  kInternal,           // a bug: should never be seen
};

const char* StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return Status(); }
  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "CodeName: message", or "OK".
  std::string ToString() const;

  // Returns a copy whose message is "context: message" (keeps the code).
  Status WithContext(const std::string& context) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgument(std::string m) { return {StatusCode::kInvalidArgument, std::move(m)}; }
inline Status NotFound(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
inline Status AlreadyExists(std::string m) { return {StatusCode::kAlreadyExists, std::move(m)}; }
inline Status IoError(std::string m) { return {StatusCode::kIoError, std::move(m)}; }
inline Status Corruption(std::string m) { return {StatusCode::kCorruption, std::move(m)}; }
inline Status NotSupported(std::string m) { return {StatusCode::kNotSupported, std::move(m)}; }
inline Status FailedPrecondition(std::string m) {
  return {StatusCode::kFailedPrecondition, std::move(m)};
}
inline Status Cancelled(std::string m) { return {StatusCode::kCancelled, std::move(m)}; }
inline Status Internal(std::string m) { return {StatusCode::kInternal, std::move(m)}; }

// Either a value or a non-OK Status.
template <typename T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  StatusOr(Status status) : status_(std::move(status)) {  // NOLINT: implicit by design
    if (status_.ok()) status_ = Internal("StatusOr constructed from an OK Status without a value");
  }

  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }
  // Precondition: ok().
  T& value() & { return *value_; }
  const T& value() const& { return *value_; }
  T&& value() && { return std::move(*value_); }
  T& operator*() & { return *value_; }
  const T& operator*() const& { return *value_; }
  T* operator->() { return &*value_; }
  const T* operator->() const { return &*value_; }

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace vmap

#define VMAP_CONCAT_INNER(a, b) a##b
#define VMAP_CONCAT(a, b) VMAP_CONCAT_INNER(a, b)

// Returns from the enclosing function when `expr` (a Status) is not OK.
#define VMAP_RETURN_IF_ERROR(expr)                 \
  do {                                             \
    ::vmap::Status vmap_status_ = (expr);          \
    if (!vmap_status_.ok()) return vmap_status_;   \
  } while (false)

// `lhs = value of expr` (a StatusOr), or returns its Status from the enclosing function.
#define VMAP_ASSIGN_OR_RETURN(lhs, expr) \
  VMAP_ASSIGN_OR_RETURN_IMPL(VMAP_CONCAT(vmap_statusor_, __LINE__), lhs, expr)
#define VMAP_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                               \
  if (!tmp.ok()) return tmp.status();              \
  lhs = std::move(tmp).value()
