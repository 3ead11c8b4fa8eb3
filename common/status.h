#pragma once
// Status and Result<T>: exception-free error propagation for bad input from outside
// (config, MJCF, wire bytes). Codes follow abseil's meanings. Programmer errors use
// TDM_CHECK (common/check.h) instead.

#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace tdm {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,     // a bad value
  kFailedPrecondition,  // a valid value the current state forbids
  kAlreadyExists,       // what would be created is there (a run folder holding a run)
  kOutOfRange,
  kNotFound,
  kUnavailable,
  kDeadlineExceeded,
  kDataLoss,
  kInternal,
};

const char* StatusCodeName(StatusCode code);

// A success or an error with a human-readable message ("where: what, got X, expected Y").
// Copyable value type; cheap when ok.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "INVALID_ARGUMENT: message", or "OK".
  std::string ToString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status OkStatus() { return Status(); }
inline Status InvalidArgumentError(std::string m) { return {StatusCode::kInvalidArgument, std::move(m)}; }
inline Status FailedPreconditionError(std::string m) { return {StatusCode::kFailedPrecondition, std::move(m)}; }
inline Status AlreadyExistsError(std::string m) { return {StatusCode::kAlreadyExists, std::move(m)}; }
inline Status OutOfRangeError(std::string m) { return {StatusCode::kOutOfRange, std::move(m)}; }
inline Status NotFoundError(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
inline Status UnavailableError(std::string m) { return {StatusCode::kUnavailable, std::move(m)}; }
inline Status DeadlineExceededError(std::string m) { return {StatusCode::kDeadlineExceeded, std::move(m)}; }
inline Status DataLossError(std::string m) { return {StatusCode::kDataLoss, std::move(m)}; }
inline Status InternalError(std::string m) { return {StatusCode::kInternal, std::move(m)}; }

// A value or a non-ok Status. Accessing value() of an error is a programmer error (aborts).
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}         // NOLINT: implicit by design
  Result(Status status) : status_(std::move(status)) {  // NOLINT
    if (status_.ok()) status_ = InternalError("Result constructed from an OK status without a value");
  }

  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }
  T& value() & {
    Demand();
    return *value_;
  }
  const T& value() const& {
    Demand();
    return *value_;
  }
  T&& value() && {
    Demand();
    return std::move(*value_);
  }
  T* operator->() {
    Demand();
    return &*value_;
  }
  const T* operator->() const {
    Demand();
    return &*value_;
  }
  T& operator*() & {
    Demand();
    return *value_;
  }
  const T& operator*() const& {
    Demand();
    return *value_;
  }

 private:
  void Demand() const;
  Status status_;
  std::optional<T> value_;
};

[[noreturn]] void AbortOnBadResultAccess(const Status& status);

template <typename T>
void Result<T>::Demand() const {
  if (!status_.ok()) AbortOnBadResultAccess(status_);
}

}  // namespace tdm

#define TDM_STATUS_CONCAT_INNER(a, b) a##b
#define TDM_STATUS_CONCAT(a, b) TDM_STATUS_CONCAT_INNER(a, b)

// Returns the Status from the enclosing function when `expr` is not ok.
#define TDM_RETURN_IF_ERROR(expr)                      \
  do {                                                 \
    ::tdm::Status tdm_status_tmp_ = (expr);            \
    if (!tdm_status_tmp_.ok()) return tdm_status_tmp_; \
  } while (0)

// `lhs = value of rexpr`, or return its Status from the enclosing function.
#define TDM_ASSIGN_OR_RETURN(lhs, rexpr) TDM_ASSIGN_OR_RETURN_IMPL(TDM_STATUS_CONCAT(tdm_result_, __LINE__), lhs, rexpr)
#define TDM_ASSIGN_OR_RETURN_IMPL(tmp, lhs, rexpr) \
  auto tmp = (rexpr);                              \
  if (!tmp.ok()) return tmp.status();              \
  lhs = std::move(tmp).value()
